"""HIL, vehicle mode: the four-wheel virtual ECU's traffic played by canplayer, the gateway with
the RAV4 map and the compact SUV profile, and candump as processes on vcan0; the scorer and
replay over candump's recording.

The ECU's ``car_hil`` run (10 s on a dry road in the 2019 RAV4's DBC layout: WHEEL_SPEEDS and
KINEMATICS at 100 Hz, BRAKE_MODULE 50 Hz, SPEED 20 Hz, the truth at 50 Hz; a firm acceleration
and a firm brake) is simulated first (``roadest-can ecu --scenario car_hil --log``: inside the
emulated VM that takes a minute of CPU, which would starve the gateway) and played in real time
by ``canplayer`` (can-utils). The gateway runs ``configs/hil/gateway_100hz.yaml`` with
``--signal-map configs/signal_maps/toyota_rav4_2019.yaml --vehicle compact_suv`` (the vehicle
estimator, loop 100 Hz). ``candump -L`` records the whole bus as the kernel delivered it (its
timestamps); ``roadest-can score`` then scores that recording: the same frames and receive
times a live scorer would see, without a second Python process taking the VM's CPU from the
gateway during the run (a live scorer in the VM lost frames and starved the gateway more).

The bounds come from rules, not from how fast this machine is. Inside the emulated VM on a
loaded host the gateway does not keep up with a 100 Hz loop (it needs about 5 % of a native core
at 100 Hz, ``make bench``; qemu TCG runs Python 13-50x slower and gets a fraction of a host core)
and stalls for up to seconds. What a gateway must do then (issue 13 item 7) is what is tested:

* nothing is lost unsaid: every input frame the player sent is read by the gateway, none
  dropped by the kernel (``rx_dropped``: the gateway asks for a socket queue of
  ``bus.receive_queue`` frames, 30 s of the 270 input frames a second, so a stall of seconds
  does not lose inputs); every RoadEstimate the gateway counted sent is on the bus; and the
  output books balance (issue 13 item 7, the rule of ``test_hil_loop``): RoadEstimates sent +
  deadlines counted skipped = the deadlines between the first and the last one sent, within the
  gateway's worst lateness (the two ticks' lateness moves their receive times);
* a late loop applies the frames with their own timestamps (the estimator steps of a tick are
  batched, in order), so each output is what the estimator gives on the inputs as they arrived:
  ``roadest-can replay`` of the bus as ``candump`` recorded it (same frames, same kernel
  timestamps, ticks exactly on time) gives, within the lateness of the live tick, every live
  status, every road class claimed with status OK, and v_est within one bit of RoadEstimate
  (0.1 m/s). A tick that sends at ``r`` took the frames the kernel had queued at some moment
  between its deadline and ``r``; its deadline is at most the gateway's worst lateness
  (``late_max``, which the next tick measures and so includes this tick's work) plus one period
  before ``r``; replay's ticks a period apart: the window is ``[r - late_max - 2 periods,
  r + 1 period]`` (before the first input, the state is what the gateway sent before the
  player began);
* a dry road is never reported as a low-friction class with status OK (issue 16), and no class
  is wrong by more than one step while OK, whatever the load. Whether the gateway says
  something on a road it can tell follows from the comparison: where replay is OK with one
  class over a live output's whole window, the live output must be too.

The live figures the scorer measured (class accuracy, v_est RMS against the truth by receive
time, which counts the gateway's lateness as error) and the gateway's CPU per cycle inside the
VM (``/proc/<pid>/stat``) are printed (``pytest -s``) and recorded in ``docs/vehicle.md``; they
are not bounded by figures that would hold only on a quiet host.
"""

from __future__ import annotations

import csv
import json
import os
import re
import signal
import subprocess
import sys
from pathlib import Path

import pytest
from hil_helpers import REPO, Procs, ecu_log, gateway_config, stats_lines, wait_until
from vcan_helpers import CHANNEL

from roadest_can.canlog import iter_log
from roadest_can.protocol.codec import decode_frame
from roadest_can.protocol.status import Status

pytestmark = pytest.mark.vcan

SCENARIO_S = 10.0  #: s, duration of car_hil
ESTIMATE_PERIOD_S = 0.010  #: s, RoadEstimate cycle of configs/hil/gateway_100hz.yaml
LOOP_PERIOD_S = 0.010  #: s, loop of configs/hil/gateway_100hz.yaml
TRUTH_HZ = 50.0  #: SimTruth rate of car_hil
V_EST_LSB_M_S = 0.1  #: m/s, RoadEstimate's v_est resolution
SIGNAL_MAP = REPO / "configs" / "signal_maps" / "toyota_rav4_2019.yaml"
VEHICLE_ARGS = ("--signal-map", str(SIGNAL_MAP), "--vehicle", "compact_suv")
ROAD_ESTIMATE, ROAD_CONDITION = 0x300, 0x302
#: bytes of socket queue for candump (-r): the recording must not drop frames either
RECORD_QUEUE_BYTES = 8 << 20


@pytest.fixture
def procs(tmp_path):
    started = Procs(tmp_path)
    yield started
    started.close()


def _inputs_accounted(text: str) -> int | None:
    """rx + rx_dropped of the gateway's last stats line (None before the first)."""
    stats = stats_lines(text)
    return int(stats[-1]["rx"]) + int(stats[-1]["rx_dropped"]) if stats else None


def process_cpu_s(pid: int) -> tuple[float, float]:
    """(CPU seconds used, seconds alive) of process ``pid`` (``/proc/<pid>/stat``)."""
    fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    tick_hz = os.sysconf("SC_CLK_TCK")
    uptime_s = float(Path("/proc/uptime").read_text().split()[0])
    cpu_s = (int(fields[11]) + int(fields[12])) / tick_hz  # utime + stime
    return cpu_s, uptime_s - int(fields[19]) / tick_hz  # minus starttime


def live_outputs(recording: Path) -> list[tuple[float, Status, int, float]]:
    """(receive time, status, road class, v_est) of each RoadEstimate + RoadCondition pair the
    gateway sent (the two go out together in one tick, RoadEstimate first)."""
    out: list[tuple[float, Status, int, float]] = []
    pending: tuple[float, dict] | None = None
    for frame in iter_log(recording, {ROAD_ESTIMATE, ROAD_CONDITION}):
        if frame.is_extended_id or frame.arbitration_id not in (ROAD_ESTIMATE, ROAD_CONDITION):
            continue
        _, values = decode_frame(frame)  # type: ignore[arg-type]
        if frame.arbitration_id == ROAD_ESTIMATE:
            pending = (frame.timestamp, values)
        elif pending is not None:
            t, est = pending
            out.append((t, Status(est["status"]), int(values["road_class"]), est["v_est"]))
            pending = None
    return out


def replay_rows(path: Path) -> list[tuple[float, Status, int, float]]:
    with path.open() as f:
        return [
            (float(r["t_s"]), Status[r["status"]], _class_value(r["road_class"]),
             float(r["v_est_m_s"]))
            for r in csv.DictReader(f)
        ]  # fmt: skip


def _class_value(name: str) -> int:
    from roadest_can.vehicle.road_class import RoadClass

    return RoadClass[name].value


def _is_input(can_id: int, config: Path, _filters: list[dict] = []) -> bool:  # noqa: B006
    """The gateway's kernel filters of ``config`` with the car's map pass ``can_id``."""
    if not _filters:
        from roadest_can.gateway.assembly import build_core
        from roadest_can.gateway.config import load_gateway_config
        from roadest_can.gateway.daemon import apply_vehicle_flags

        gateway = apply_vehicle_flags(load_gateway_config(config), "compact_suv", str(SIGNAL_MAP))
        _filters.extend(build_core(gateway).gate.can_filters())
    return any(can_id & f["can_mask"] == f["can_id"] & f["can_mask"] for f in _filters)


def compare(live, replay, before_s: float, after_s: float) -> dict[str, object]:
    """Each live output against replay's outputs in ``[r - before_s, r + after_s]``: its status
    among theirs, its class (status OK) among their OK classes, its v_est within one bit of
    their range. Returns the counts and the first mismatches."""
    import bisect

    times = [row[0] for row in replay]
    n = status_ok = class_ok = ok_claims = v_ok = 0
    misses: list[str] = []
    for r, status, road_class, v in live:
        lo = bisect.bisect_left(times, r - before_s)
        hi = bisect.bisect_right(times, r + after_s)
        window = replay[lo:hi]
        if not window:
            continue
        n += 1
        statuses = {w[1] for w in window}
        status_ok += status in statuses
        if status is Status.OK:
            ok_claims += 1
            class_ok += road_class in {w[2] for w in window if w[1] is Status.OK}
        v_lo, v_hi = min(w[3] for w in window), max(w[3] for w in window)
        v_ok += v_lo - V_EST_LSB_M_S <= v <= v_hi + V_EST_LSB_M_S
        if (
            status not in statuses
            or not v_lo - V_EST_LSB_M_S <= v <= v_hi + V_EST_LSB_M_S
            or (
                status is Status.OK
                and road_class not in {w[2] for w in window if w[1] is Status.OK}
            )
        ) and len(misses) < 5:
            misses.append(
                f"{r:.3f}: live {status.name} class {road_class} v {v}; replay "
                f"{sorted(s.name for s in statuses)} v {v_lo:.2f}..{v_hi:.2f}"
            )
    return {"outputs": n, "status": status_ok, "ok_claims": ok_claims, "class": class_ok,
            "v_est": v_ok, "misses": misses}  # fmt: skip


def test_car_ecu_vehicle_gateway_and_scorer_on_vcan(procs, tmp_path, tmp_path_factory):
    log = ecu_log(tmp_path_factory, "--scenario", "car_hil")
    config = gateway_config(tmp_path)
    recording = tmp_path / "bus.log"
    with recording.open("wb") as out:  # candump -L of the whole bus, as the kernel delivered it
        recorder = subprocess.Popen(
            ["candump", "-L", "-d", "-r", str(RECORD_QUEUE_BYTES), CHANNEL],
            stdout=out, stderr=subprocess.STDOUT,
        )  # fmt: skip
    try:
        gateway = procs.gateway(config, "gateway", *VEHICLE_ARGS)
        player = procs.start("canplayer", "canplayer", "-I", str(log), f"{CHANNEL}={CHANNEL}")
        assert player.wait_exit(300) == 0, player.text()
        # a late loop reads what the kernel queued for it: wait until every input is read or
        # counted dropped (the stats line every 2 s), then stop
        sent_inputs = sum(1 for f in iter_log(log) if _is_input(f.arbitration_id, config))
        wait_until(lambda: _inputs_accounted(gateway.text()) == sent_inputs,
                   f"the gateway to account for the {sent_inputs} input frames")  # fmt: skip
        assert gateway.alive(), gateway.text()
        cpu_s, alive_s = process_cpu_s(gateway.popen.pid)
        assert gateway.stop() == 0, gateway.text()
    finally:
        recorder.send_signal(signal.SIGTERM)
        recorder.wait(30)
    recorded = recording.read_text()
    assert "DROPCOUNT" not in recorded, "candump lost frames: the comparison needs all of them"
    # the scorer over the recording: the bus as the kernel delivered it, timed by its timestamps
    report = tmp_path / "score.json"
    scored = subprocess.run(
        [sys.executable, "-m", "roadest_can", "score", str(recording), "--json", str(report)],
        capture_output=True, text=True, timeout=600, check=False,
    )  # fmt: skip
    assert scored.returncode == 0, scored.stderr[-3000:]

    result = json.loads(report.read_text())
    car = result["car"]
    stopped = gateway.text().splitlines()[-1]
    stopped_stats = stats_lines(gateway.text())[-1]
    print(f"HIL car: {' | '.join(scored.stdout.strip().splitlines()[-2:])}")
    print(f"HIL car: statuses {result['estimate_status']}; gateway: {stopped}")
    ticks = int(stopped_stats["estimates"]) + int(stopped_stats["skipped"])
    print(
        f"HIL car: gateway CPU {cpu_s:.1f} s in {alive_s:.1f} s"
        f" ({100 * cpu_s / alive_s:.0f} % of a vCPU; {1e3 * cpu_s / ticks:.1f} ms a 10 ms cycle)"
    )
    # the whole run was seen, and the player kept real time (else the frames' timing is not the
    # scenario's and nothing is measured)
    assert result["truth_span_s"] >= SCENARIO_S - 0.5
    assert result["truth_span_s"] < 1.25 * SCENARIO_S, (
        f"canplayer took {result['truth_span_s']:.1f} s of wall time for the"
        f" {SCENARIO_S:.0f} s scenario: this machine is too slow or loaded for it"
    )
    # input books: every frame the player sent on the map's ids was read (none dropped)
    assert int(stopped_stats["rx"]) == sent_inputs, (sent_inputs, stopped)
    assert "ignored=0" in stopped, stopped
    rejected = re.search(r"rejected=(\S+)", stopped).group(1)
    reasons = {} if rejected == "none" else dict(r.split("=") for r in rejected.split(","))
    # only the estimator's own plausibility gates (a wheel speed's chi-square gate, the
    # accelerometer against the wheels) rejected samples; replay of the recording, below, too
    assert set(reasons) <= {"innovation", "implausible"}, stopped
    # output books (the rule of test_hil_loop, issue 13 item 7): each RoadEstimate deadline
    # is sent or counted skipped. Every tick has a deadline due (loop and RoadEstimate share
    # the 10 ms period), so the deadlines run from the first RoadEstimate sent to the last:
    # their count is the time between the two (receive times) over the period, give or take
    # the two ticks' lateness (at most late_max). Nothing sent is lost on the way: the
    # recording holds every RoadEstimate the gateway counted sent. (The scorer's own books
    # from EstimatorStatus unwrap its 8-bit ``overruns`` by this same rule, docs/protocol.md,
    # so in a stall of more than 255 cycles they would check nothing more: the gateway's own
    # count is checked here instead.)
    late_max_s = float(stopped_stats["late_max"].removesuffix("us")) * 1e-6
    sent = [t for t, _, _, _ in live_outputs(recording)]
    estimates, skipped = int(stopped_stats["estimates"]), int(stopped_stats["skipped"])
    assert stopped_stats["tx_errors"] == "0", stopped
    assert len(sent) == estimates, (len(sent), stopped)
    deadlines = (sent[-1] - sent[0]) / ESTIMATE_PERIOD_S + 1
    slack = late_max_s / ESTIMATE_PERIOD_S + 1
    assert abs(estimates + skipped - deadlines) <= slack, (deadlines, slack, stopped)
    assert result["bad_frames"] == {}
    # the figures of a car (issue 16), by rule, whatever the load
    assert car["false_low_friction_s"] == 0.0, car
    assert car["ok_s"] == 0.0 or car["within_one_class_ok"] == 1.0, car

    # live against replay of the same inputs as they arrived
    replay_csv = tmp_path / "replay.csv"
    done = subprocess.run(
        [sys.executable, "-m", "roadest_can", "replay", "--config", str(config), *VEHICLE_ARGS,
         "--quiet", "--out", str(tmp_path / "replay.log"), "--csv", str(replay_csv),
         str(recording)],
        capture_output=True, text=True, timeout=600, check=False,
    )  # fmt: skip
    assert done.returncode == 0, done.stderr[-3000:]
    replay = replay_rows(replay_csv)
    first, last = replay[0][0], replay[-1][0]
    outputs = live_outputs(recording)
    live = [o for o in outputs if first <= o[0] <= last]
    # a late tick sending after the first input may have read the bus before it arrived: its
    # state is the gateway's before any input, which is what it sent before the player began
    before_inputs = [o for o in outputs if o[0] < first]
    assert before_inputs, "no output before the inputs: the gateway was not running"
    replay.insert(0, (first - 1e-6, *before_inputs[-1][1:]))
    agreement = compare(live, replay, late_max_s + 2 * LOOP_PERIOD_S, LOOP_PERIOD_S)
    replay_ok = sum(1 for row in replay if row[1] is Status.OK)
    print(
        f"HIL car: live against replay of the recorded inputs: {agreement};"
        f" replay OK {replay_ok * LOOP_PERIOD_S:.2f} s"
    )
    n = agreement["outputs"]
    assert n >= 0.5 * len(live) and n > 0, agreement
    assert agreement["status"] == n, agreement
    assert agreement["class"] == agreement["ok_claims"], agreement
    assert agreement["v_est"] == n, agreement
