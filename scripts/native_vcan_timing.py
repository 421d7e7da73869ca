#!/usr/bin/env python3
"""Timing of the live gateway on a NATIVE vcan: loop lateness and WheelSpeed -> RoadEstimate age.

    modprobe vcan; ip link add dev vcan0 type vcan; ip link set up vcan0
    .venv/bin/python scripts/native_vcan_timing.py --out out/native_vcan_timing.json

The gateway runs in this process (so its scheduler's lateness statistics can be read: p50, p99,
max, overruns) on ``socketcan:<channel>`` with ``--config`` (default ``configs/gateway.yaml``,
loop 1 kHz); the virtual ECU's traffic is a ``roadest-can ecu --log`` log played by ``canplayer``
and the bus is recorded by ``candump -L`` (both C programs in their own processes, so they take
nothing from the gateway's interpreter). From the recording's kernel timestamps: for every
RoadEstimate frame, the age of the newest WheelSpeed frame before it (input-to-output latency as
the bus sees it, including the wait for the next tick and the 10 ms RoadEstimate cycle).

Refuses to run inside the project's emulated VM (``ROADEST_IN_VM=1``: TCG timing means nothing)
and without a usable native vcan. Writes JSON; exit status 0, or 2 when it refuses.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import logging
import os
import platform
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

import numpy as np

from roadest_can.canlog import iter_log
from roadest_can.ecu.player import write_log
from roadest_can.ecu.traffic import TrafficConfig, generate
from roadest_can.gateway.config import load_gateway_config
from roadest_can.gateway.daemon import GatewayDaemon
from roadest_can.physics.params import load_vehicle_params
from roadest_can.physics.scenario import load_scenario
from roadest_can.resources import config_path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tools"))  # the VM harness (tooling)
from roadest_vm.runner import IN_VM_ENV  # noqa: E402
from roadest_vm.vcan import native_vcan_problem  # noqa: E402

log = logging.getLogger("native_vcan_timing")

WHEEL_SPEED_ID, ROAD_ESTIMATE_ID = 0x100, 0x300
START_DELAY_S = 1.0  #: s between the gateway starting and canplayer starting
#: s; a RoadEstimate whose newest WheelSpeed is older than this was sent while inputs were stale
MAX_AGE_S = 0.5


def refusal(channel: str) -> str | None:
    if os.environ.get(IN_VM_ENV) == "1":
        return "inside the emulated test VM: timing figures are only taken on a native vcan"
    problem = native_vcan_problem(channel)
    if problem is not None:
        return (f"no native {channel} ({problem}); set one up with: modprobe vcan; "
                f"ip link add dev {channel} type vcan; ip link set up {channel}")  # fmt: skip
    return None


def percentiles_us(values: list[float]) -> dict[str, float]:
    if not values:
        return {"n": 0}
    p50, p99 = np.percentile(np.asarray(values), [50, 99])
    return {"n": len(values), "p50_us": p50 * 1e6, "p99_us": p99 * 1e6, "max_us": max(values) * 1e6}


def input_to_output_ages(recording: Path) -> list[float]:
    """Per RoadEstimate: its timestamp minus the newest earlier WheelSpeed's (s)."""
    frames = sorted(
        (f.timestamp, f.arbitration_id)
        for f in iter_log(recording, (WHEEL_SPEED_ID, ROAD_ESTIMATE_ID))
        if f.arbitration_id in (WHEEL_SPEED_ID, ROAD_ESTIMATE_ID) and not f.is_extended_id
    )
    ages, last_input = [], None
    for t, frame_id in frames:
        if frame_id == WHEEL_SPEED_ID:
            last_input = t
        elif last_input is not None and t - last_input < MAX_AGE_S:
            ages.append(t - last_input)
    return ages


def measure(args: argparse.Namespace, work: Path) -> dict[str, object]:
    scenario = load_scenario(args.scenario)
    traffic_log = work / "ecu.log"
    traffic = TrafficConfig(input_rate_hz=args.rate, channel=args.channel)
    frames = write_log(generate(scenario, load_vehicle_params(), traffic), traffic_log,
                       args.channel)  # fmt: skip
    config = load_gateway_config(args.config).with_bus(f"socketcan:{args.channel}")
    config = dataclasses.replace(
        config,
        state=dataclasses.replace(config.state, file=None, status_file=str(work / "status.json")),
    )
    recording = work / "recording.log"
    with recording.open("w") as out:
        candump = subprocess.Popen(["candump", "-L", args.channel], stdout=out)
    player: list[subprocess.Popen[bytes]] = []
    timer = threading.Timer(
        START_DELAY_S,
        lambda: player.append(subprocess.Popen(
            ["canplayer", "-I", str(traffic_log), f"{args.channel}={args.channel}"]
        )),
    )  # fmt: skip
    daemon = GatewayDaemon(
        config, None, max_runtime_s=START_DELAY_S + scenario.duration_s + args.tail
    )
    daemon.install_signal_handlers()
    timer.start()
    try:
        daemon.run()
    finally:
        timer.cancel()
        for proc in player:
            proc.wait(30)
        time.sleep(0.2)
        candump.terminate()
        candump.wait(10)
    assert daemon.scheduler is not None and daemon.link is not None
    lateness = daemon.scheduler.stats.summary()
    counters = daemon.link.counters
    return {
        "what": "gateway loop lateness after its deadline; age of the newest WheelSpeed at each "
        "RoadEstimate (kernel timestamps from candump -L)",
        "host": {"platform": platform.platform(), "python": sys.version.split()[0],
                 "cpus": os.cpu_count(), "date": time.strftime("%Y-%m-%d %H:%M:%S")},
        "config": str(args.config), "loop_rate_hz": config.loop.rate_hz,
        "scenario": scenario.name, "input_rate_hz": args.rate or scenario.rate_hz,
        "ecu_frames": frames,
        "loop_lateness": {
            "ticks": lateness.ticks, "overruns": lateness.overruns,
            "p50_us": lateness.p50_s * 1e6, "p99_us": lateness.p99_s * 1e6,
            "max_us": lateness.max_s * 1e6,
        },
        "wheelspeed_to_roadestimate": percentiles_us(input_to_output_ages(recording)),
        "gateway": {"received": counters.received, "sent": counters.sent,
                    "overflow": counters.overflow, "send_errors": counters.send_errors,
                    "accepted": daemon.core.gate.accepted, "ignored": daemon.core.gate.ignored},
    }  # fmt: skip


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--channel", default="vcan0")
    parser.add_argument("--config", type=Path, default=config_path("gateway.yaml"))
    parser.add_argument("--scenario", default="paper")
    parser.add_argument("--rate", type=float, help="ECU input rate, Hz (default: the scenario's)")
    parser.add_argument("--tail", type=float, default=1.0, help="s to run after the traffic")
    parser.add_argument("--out", type=Path, default=Path("out/native_vcan_timing.json"))
    args = parser.parse_args(argv)
    logging.basicConfig(level=logging.WARNING, format="%(levelname)s %(name)s: %(message)s")
    why = refusal(args.channel)
    if why is not None:
        print(f"native_vcan_timing: refusing: {why}", file=sys.stderr)
        return 2
    with tempfile.TemporaryDirectory(prefix="roadest-timing-") as tmp:
        result = measure(args, Path(tmp))
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(result, indent=1) + "\n")
    loop, age = result["loop_lateness"], result["wheelspeed_to_roadestimate"]
    print(json.dumps({"loop_lateness": loop, "wheelspeed_to_roadestimate": age}))
    print(f"written to {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
