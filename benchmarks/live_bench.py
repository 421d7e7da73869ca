"""Figure 4: the live gateway on the in-process virtual bus (python-can ``virtual``).

The real :class:`~roadest_can.gateway.daemon.GatewayDaemon` (1 kHz loop) runs in a thread; a
sender thread plays the paper scenario's WheelSpeed and WheelTorque frames at 1 kHz each (2 kHz
input) on absolute deadlines, plus foreign frames when asked; a listener bus records what the
gateway sends. Measured:

* CPU share of one core: CPU time of the gateway's own two threads (the loop, and the bus link's
  thread: it only opens the bus when the loop reads it, ``bus.receive: loop``, the default; it
  reads every frame in ``thread`` mode), read from their thread CPU clocks, over the wall time of
  the run (the sender is not counted); the main run is repeated and each run reported, in both
  receive modes; and, as the floor, the share of a thread that only waits on the same 1 kHz
  deadlines;
* loop lateness p50/p99/max from the scheduler's ``LatenessStats``;
* WheelSpeed -> next RoadEstimate latency (send times on the virtual bus), and the age of the
  newest WheelSpeed when a RoadEstimate goes out;
* the highest input rate (inputs + foreign) absorbed without a drop: every input frame accepted,
  no receive-queue overflow;
* resident memory (VmRSS, VmHWM) of this process, which runs only this benchmark.

On the virtual bus every frame is deep-copied per receiver and filtered in Python, and sender,
gateway and listener share one interpreter (one GIL), so this is a pessimistic stand-in for
SocketCAN, where the kernel filters foreign ids. Native vcan is measured by
``scripts/native_vcan_timing.py`` where one exists.
"""

from __future__ import annotations

import dataclasses
import itertools
import threading
import time
from typing import Any

import can
import numpy as np

from benchmarks.common import OUT_DIR, paper_frames
from roadest_can.gateway.assembly import build_core
from roadest_can.gateway.config import ReceiveMode, load_gateway_config
from roadest_can.gateway.daemon import GatewayDaemon
from roadest_can.gateway.scheduler import DeadlineScheduler, set_timer_slack
from roadest_can.protocol.dbc import frame_id

ROAD_ESTIMATE_ID = frame_id("RoadEstimate")
WHEEL_SPEED_ID = frame_id("WheelSpeed")
INPUT_IDS = (WHEEL_SPEED_ID, frame_id("WheelTorque"))
SPEED_PERIOD_S = 0.001
FOREIGN_ID = 0x555


def _rss_kb() -> dict[str, int]:
    out = {}
    for line in open("/proc/self/status"):
        if line.startswith(("VmRSS", "VmHWM")):
            key, value = line.split(":")
            out[key] = int(value.split()[0])
    return out


def _thread_cpu_s(thread: threading.Thread) -> float:
    assert thread.ident is not None
    return time.clock_gettime(time.pthread_getcpuclockid(thread.ident))


class _Sender(threading.Thread):
    """Plays input frames at 1 kHz (both ids per tick) and ``foreign_hz`` foreign frames."""

    def __init__(self, channel: str, duration_s: float, foreign_hz: float) -> None:
        super().__init__(name="bench-sender", daemon=True)
        self.bus = can.Bus(interface="virtual", channel=channel, receive_own_messages=False)
        frames = [m for m in paper_frames() if m.arbitration_id in INPUT_IDS]
        self.inputs = frames  # pairs at the same timestamp, torque first
        self.duration_s = duration_s
        self.foreign_per_ms = foreign_hz / 1000.0
        self.sent_inputs = 0
        self.sent_foreign = 0
        self.wheel_speed_times: list[float] = []
        self.elapsed_s = 0.0

    def run(self) -> None:
        foreign = can.Message(arbitration_id=FOREIGN_ID, data=bytes(8), is_extended_id=False)
        pairs = itertools.cycle(range(0, len(self.inputs) - 1, 2))
        started = time.monotonic()
        due = started
        owed = 0.0
        n_ticks = int(self.duration_s * 1000)
        for _ in range(n_ticks):
            due += 0.001
            delay = due - time.monotonic()
            if delay > 0:
                time.sleep(delay)
            k = next(pairs)
            for msg in (self.inputs[k], self.inputs[k + 1]):
                self.bus.send(msg)
                if msg.arbitration_id == WHEEL_SPEED_ID:
                    self.wheel_speed_times.append(time.time())
            self.sent_inputs += 2
            owed += self.foreign_per_ms
            while owed >= 1.0:
                self.bus.send(foreign)
                self.sent_foreign += 1
                owed -= 1.0
        self.elapsed_s = time.monotonic() - started
        self.bus.shutdown()


def run_once(
    duration_s: float, foreign_hz: float, listen: bool, tag: str, receive: str = "loop"
) -> dict[str, Any]:
    channel = f"bench-{tag}-{time.monotonic_ns()}"
    base = load_gateway_config()
    config = dataclasses.replace(
        base,
        bus=dataclasses.replace(base.bus, interface="virtual", channel=channel,
                                receive=ReceiveMode(receive)),
        loop=dataclasses.replace(base.loop, stats_interval_s=0.0),
        state=dataclasses.replace(base.state, file=None,
                                  status_file=str(OUT_DIR / f"live-status-{tag}.json")),
    )  # fmt: skip
    listener = can.Bus(interface="virtual", channel=channel) if listen else None
    # stopped by stop_requested below once measured; max_runtime_s only ends a run whose
    # sender died. It must outlast a starved sender (a loaded host stretches its 1 kHz
    # pacing), or the loop thread ends before its CPU clock is read
    daemon = GatewayDaemon(config, max_runtime_s=10.0 * duration_s + 30.0)
    loop = threading.Thread(target=daemon.run, name="gateway-loop", daemon=True)
    loop.start()
    deadline = time.monotonic() + 5.0
    while (daemon.link is None or not daemon.link.wait_open(0.01)) and time.monotonic() < deadline:
        time.sleep(0.01)
    assert daemon.link is not None and daemon.link.thread is not None
    rx = daemon.link.thread
    sender = _Sender(channel, duration_s, foreign_hz)
    loop0, rx0 = _thread_cpu_s(loop), _thread_cpu_s(rx)
    wall0 = time.monotonic()
    sender.start()
    sender.join()
    time.sleep(0.3)  # let the gateway drain what is queued
    loop1, rx1 = _thread_cpu_s(loop), _thread_cpu_s(rx)
    wall1 = time.monotonic()
    cpu0, cpu1 = loop0 + rx0, loop1 + rx1
    counters = dataclasses.asdict(daemon.link.counters)
    gate = daemon.core.gate
    accepted = gate.accepted
    lateness = daemon.scheduler.stats.summary() if daemon.scheduler else None
    daemon.stop_requested.set()
    loop.join(5.0)
    result: dict[str, Any] = {
        "receive": receive,
        "duration_s": duration_s,
        "input_hz_sent": sender.sent_inputs / sender.elapsed_s,
        "foreign_hz_sent": sender.sent_foreign / sender.elapsed_s,
        "total_hz_sent": (sender.sent_inputs + sender.sent_foreign) / sender.elapsed_s,
        "inputs_sent": sender.sent_inputs,
        "inputs_accepted": accepted,
        "rejected": gate.rejected,
        "overflow": counters["overflow"],
        "no_drop": counters["overflow"] == 0 and accepted == sender.sent_inputs,
        "cpu_share_of_one_core": (cpu1 - cpu0) / (wall1 - wall0),
        "cpu_share_loop_thread": (loop1 - loop0) / (wall1 - wall0),
        "cpu_share_link_thread": (rx1 - rx0) / (wall1 - wall0),
        "threads": {"loop": loop.native_id, "link": rx.native_id},  # for perf (profile_live.py)
    }
    if lateness is not None:
        result["lateness_us"] = {"p50": lateness.p50_s * 1e6, "p99": lateness.p99_s * 1e6,
                                 "max": lateness.max_s * 1e6, "ticks": lateness.ticks,
                                 "overruns": lateness.overruns}  # fmt: skip
    if listener is not None:
        estimates = []
        while (msg := listener.recv(timeout=0)) is not None:
            if msg.arbitration_id == ROAD_ESTIMATE_ID:
                estimates.append(msg.timestamp)
        listener.shutdown()
        result["latency_ms"] = _latency(np.array(sender.wheel_speed_times), np.array(estimates))
    return result


def _latency(speed_s: np.ndarray, estimate_s: np.ndarray) -> dict[str, float]:
    if len(speed_s) == 0 or len(estimate_s) == 0:
        return {}
    idx = np.searchsorted(estimate_s, speed_s, side="left")
    ok = idx < len(estimate_s)
    to_next = estimate_s[idx[ok]] - speed_s[ok]
    # the age only while the sender runs (the gateway goes on sending as its inputs go stale)
    during = estimate_s[estimate_s <= speed_s[-1] + SPEED_PERIOD_S]
    j = np.searchsorted(speed_s, during, side="right") - 1
    age = during[j >= 0] - speed_s[j[j >= 0]]
    p = np.percentile
    return {
        "speed_to_next_estimate_p50": float(p(to_next, 50) * 1e3),
        "speed_to_next_estimate_p99": float(p(to_next, 99) * 1e3),
        "speed_to_next_estimate_max": float(to_next.max() * 1e3),
        "newest_speed_age_at_estimate_p50": float(p(age, 50) * 1e3),
        "newest_speed_age_at_estimate_p99": float(p(age, 99) * 1e3),
        "estimates": float(len(estimate_s)),
    }


def idle_loop(duration_s: float) -> dict[str, float]:
    """The floor: a thread that only waits on the 1 kHz deadlines (timer slack as the daemon
    sets it), with nothing to do: its CPU share and lateness on this machine."""
    result: dict[str, float] = {}

    def loop() -> None:
        set_timer_slack(load_gateway_config().loop.timer_slack_ns)
        scheduler = DeadlineScheduler(0.001)
        cpu0, wall0 = time.thread_time(), time.monotonic()
        while time.monotonic() - wall0 < duration_s:
            scheduler.wait()
        result["cpu_share_of_one_core"] = (time.thread_time() - cpu0) / (time.monotonic() - wall0)
        summary = scheduler.stats.summary()
        result["lateness_p50_us"] = 1e6 * summary.p50_s
        result["lateness_p99_us"] = 1e6 * summary.p99_s

    thread = threading.Thread(target=loop, name="bench-idle-loop")
    thread.start()
    thread.join()
    return result


def core_work_per_tick() -> dict[str, float]:
    """The gateway's own work in a tick without the sleep or a bus: the paper's WheelSpeed and
    WheelTorque ``can.Message`` objects through ``on_frame`` and one ``tick`` per millisecond."""
    frames = [m for m in paper_frames() if m.arbitration_id in INPUT_IDS]
    core = build_core(load_gateway_config())
    ticks = 0
    cpu0 = time.thread_time()
    for k in range(0, len(frames) - 1, 2):
        core.on_frame(frames[k])
        core.on_frame(frames[k + 1])
        core.tick(frames[k + 1].timestamp + 0.0005)
        ticks += 1
    return {"ticks": ticks, "cpu_us_per_tick": 1e6 * (time.thread_time() - cpu0) / ticks}


def _median_run(runs: list[dict[str, Any]]) -> dict[str, Any]:
    """The run of median CPU share (the upper median of an even count)."""
    ordered = sorted(runs, key=lambda r: r["cpu_share_of_one_core"])
    return ordered[len(ordered) // 2]


def _spread(runs: list[dict[str, Any]]) -> dict[str, Any]:
    cpu = [r["cpu_share_of_one_core"] for r in runs]
    p99 = [r["lateness_us"]["p99"] for r in runs]
    return {
        "runs": len(runs),
        "cpu_share_each": cpu,
        "cpu_share_median": float(np.median(cpu)),
        "cpu_share_min": min(cpu),
        "cpu_share_max": max(cpu),
        "runs_cpu_share_at_most_0.10": sum(c <= 0.10 for c in cpu),
        "lateness_p99_us_each": p99,
        "lateness_p99_us_median": float(np.median(p99)),
        "runs_lateness_p99_under_200_us": sum(p < 200.0 for p in p99),
    }


def run(quick: bool) -> dict[str, Any]:
    OUT_DIR.mkdir(parents=True, exist_ok=True)
    idle = idle_loop(1.0 if quick else 5.0)
    work = core_work_per_tick()
    # the main run, repeated, each receive mode in turn so that the machine's drift meets both
    pairs, duration = (1, 2.0) if quick else (5, 6.0)
    runs: dict[str, list[dict[str, Any]]] = {"loop": [], "thread": []}
    for k in range(pairs):
        for receive in ("loop", "thread"):
            tag = f"main-{receive}-{k}"
            runs[receive].append(run_once(duration, 0.0, listen=True, tag=tag, receive=receive))
    main = _median_run(runs["loop"])
    rates = (4000.0,) if quick else (2000.0, 4000.0, 6000.0, 8000.0, 12000.0, 16000.0)
    steps = [run_once(1.0 if quick else 3.0, hz, listen=False, tag=f"f{int(hz)}") for hz in rates]
    absorbed = max((s["total_hz_sent"] for s in steps if s["no_drop"]), default=None)
    spread = {receive: _spread(mode_runs) for receive, mode_runs in runs.items()}
    return {
        "bus": "python-can virtual (in-process)",
        "native_vcan": "not measured here: no SocketCAN on this machine "
        "(scripts/native_vcan_timing.py where vcan exists)",
        "idle_1khz_loop": idle,
        "core_work_per_tick": work,
        "main": main,
        "main_runs": spread,
        "main_thread_mode": _median_run(runs["thread"]),
        "foreign_load_steps": steps,
        "max_total_rate_absorbed_hz": absorbed,
        "memory_kb": _rss_kb(),
        "targets": {
            "cpu_share <= 0.10 (median run)": spread["loop"]["cpu_share_median"] <= 0.10,
            "lateness p99 < 200 us (median run)": spread["loop"]["lateness_p99_us_median"] < 200.0,
            "absorbed > 8000 frames/s": absorbed is not None and absorbed > 8000.0,
        },
    }
