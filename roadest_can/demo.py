"""The demo: virtual ECU and gateway on one bus in real time, scored, plotted.

The ECU (a thread) plays a scenario onto the bus, the gateway daemon runs its normal loop on the
same bus, and a scorer on a third connection collects SimTruth and RoadEstimate, prints a live
line twice a second and, at the end, writes a PNG plot and a summary (JSON and Markdown).
"""

from __future__ import annotations

import dataclasses
import json
import logging
import sys
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import can

from roadest_can.canlog import CandumpWriter
from roadest_can.ecu.faults import FaultConfig, FaultInjector
from roadest_can.ecu.player import play_realtime
from roadest_can.ecu.traffic import TrafficConfig, generate
from roadest_can.errors import FrameError
from roadest_can.gateway.config import GatewayConfig
from roadest_can.gateway.daemon import GatewayDaemon
from roadest_can.physics.params import load_vehicle_params
from roadest_can.physics.scenario import Scenario
from roadest_can.protocol.codec import decode_frame
from roadest_can.protocol.dbc import frame_id
from roadest_can.protocol.status import Status
from roadest_can.scoring import Score, ThetaScorer
from roadest_can.typed_config import as_mapping

log = logging.getLogger(__name__)


@dataclass
class Recording:
    """What the scorer saw on the bus, times relative to the first frame."""

    truth: list[tuple[float, float, float]] = field(default_factory=list)  # t, theta, v
    estimate: list[tuple[float, float, float, str]] = field(
        default_factory=list
    )  # t, theta, v, status
    bad_frames: int = 0


def _listen(
    bus: can.BusABC,
    rec: Recording,
    stop: threading.Event,
    t0: list[float],
    recorder: CandumpWriter | None,
) -> None:
    shown_ids = (frame_id("SimTruth"), frame_id("RoadEstimate"))
    while not stop.is_set():
        msg = bus.recv(timeout=0.1)
        if msg is None:
            continue
        if recorder is not None:
            recorder.write(msg)
        if msg.arbitration_id not in shown_ids:
            continue
        if not t0:
            t0.append(msg.timestamp)
        t = msg.timestamp - t0[0]
        try:
            name, values = decode_frame(msg)
        except FrameError:
            rec.bad_frames += 1
            continue
        if name == "SimTruth":
            rec.truth.append((t, values["theta"], values["v"]))
        else:
            rec.estimate.append(
                (t, values["theta"], values["v_est"], Status(int(values["status"])).name)
            )


def run_demo(
    scenario: Scenario,
    config: GatewayConfig,
    out_dir: Path,
    live: bool = True,
    record: Path | None = None,
) -> tuple[Score, Path, Path]:
    """Run the demo; returns the score, the plot path and the summary path.

    ``record``: also write every frame seen on the bus to this candump log (as ``candump -L``).
    """
    params = load_vehicle_params(config.vehicle)
    channel = config.bus.channel
    interface = config.bus.interface
    daemon = GatewayDaemon(config, None, max_runtime_s=scenario.duration_s + 0.5)
    rec = Recording()
    stop = threading.Event()
    t0: list[float] = []
    ecu_bus = can.Bus(interface=interface, channel=channel)
    score_bus = can.Bus(interface=interface, channel=channel)
    injector = FaultInjector(FaultConfig())
    frames = list(generate(scenario, params, TrafficConfig(channel=channel), injector=injector))
    recorder = CandumpWriter(record, channel) if record is not None else None
    listener = threading.Thread(
        target=_listen, args=(score_bus, rec, stop, t0, recorder), daemon=True
    )
    listener.start()
    ecu_counts: dict[str, int] = {}

    def ecu() -> None:
        time.sleep(0.2)  # let the gateway open its bus first
        ecu_counts.update(play_realtime(frames, ecu_bus, stop))
        # the gateway stops with the ECU: running on, it would end on SENSOR_TIMEOUT
        daemon.stop_requested.set()

    ecu_thread = threading.Thread(target=ecu, daemon=True)
    ecu_thread.start()
    viewer = threading.Thread(target=_view, args=(rec, stop), daemon=True)
    if live:
        viewer.start()
    switch_interval = sys.getswitchinterval()
    sys.setswitchinterval(0.0002)  # three threads share the GIL: keep hand-overs short
    try:
        daemon.run()
    finally:
        sys.setswitchinterval(switch_interval)
        stop.set()
        ecu_thread.join(2.0)
        listener.join(2.0)
        ecu_bus.shutdown()
        score_bus.shutdown()
        if recorder is not None:
            recorder.close()
        if live:
            viewer.join(1.0)
            print(file=sys.stderr)
    scorer = ThetaScorer()
    for t, theta, _ in rec.truth:
        scorer.add_truth(t, theta)
    for t, theta, _, _ in rec.estimate:
        scorer.add_estimate(t, theta)
    score = scorer.score()
    out_dir.mkdir(parents=True, exist_ok=True)
    plot = out_dir / "demo.png"
    _plot(rec, scenario, plot)
    summary = out_dir / "summary.json"
    document = {
        "scenario": scenario.name,
        "bus": f"{interface}:{channel}",
        "estimator": as_mapping(config.estimator),
        "score": dataclasses.asdict(score),
        "frames": {
            "truth": len(rec.truth),
            "estimates": len(rec.estimate),
            "undecodable": rec.bad_frames,
        },
        "ecu": ecu_counts,
        "gateway": daemon.final_stats or daemon.stats_line(),
        "statuses": _status_counts(rec),
    }
    summary.write_text(json.dumps(document, indent=2) + "\n")
    (out_dir / "summary.md").write_text(_markdown(document))
    return score, plot, summary


def _status_counts(rec: Recording) -> dict[str, int]:
    counts: dict[str, int] = {}
    for *_, status in rec.estimate:
        counts[status] = counts.get(status, 0) + 1
    return counts


def _view(rec: Recording, stop: threading.Event) -> None:
    while not stop.wait(0.5):
        if rec.truth and rec.estimate:
            t, theta, _ = rec.truth[-1]
            _, est, v, status = rec.estimate[-1]
            bar = "#" * int(round(est * 10))
            print(
                f"\rt={t:5.1f} s  theta true {theta:5.3f}  est {est:5.3f}  v {v:5.1f} m/s  "
                f"{status:<14} {bar:<30}",
                end="",
                file=sys.stderr,
                flush=True,
            )


def _plot(rec: Recording, scenario: Scenario, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (ax1, ax2) = plt.subplots(2, 1, figsize=(9, 6), sharex=True)
    if rec.truth:
        t, theta, v = zip(*rec.truth, strict=True)
        ax1.plot(t, theta, "k-", label="true theta (SimTruth)")
        ax2.plot(t, v, "k-", label="true v")
    if rec.estimate:
        t, theta, v, _ = zip(*rec.estimate, strict=True)
        ax1.plot(t, theta, "C0-", lw=1, label="estimate (RoadEstimate)")
        ax2.plot(t, v, "C0-", lw=1, label="v_est")
    ax1.set_ylabel("theta")
    ax1.legend(loc="upper left")
    ax2.set_ylabel("m/s")
    ax2.set_xlabel("s")
    ax2.legend(loc="upper right")
    fig.suptitle(f"roadest-can demo: {scenario.name} on the bus, in real time")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def _markdown(doc: dict[str, Any]) -> str:
    s = doc["score"]
    lines = [
        f"# roadest-can demo: {doc['scenario']} on {doc['bus']}",
        "",
        "Made by `roadest-can demo` (the virtual ECU and the gateway in real time on one bus).",
        "",
        "| metric | value |",
        "|---|---|",
        f"| theta ISE (s) | {s['ise_theta']:.4f} |",
        f"| RMS theta error | {s['rms_theta_error']:.4f} |",
        f"| final theta error | {s['final_theta_error']:.4f} |",
        f"| RoadEstimate frames scored | {s['estimates']} |",
        f"| statuses | {', '.join(f'{k} {v}' for k, v in doc['statuses'].items())} |",
        "",
        f"Gateway: `{doc['gateway']}`",
        "",
    ]
    return "\n".join(lines)
