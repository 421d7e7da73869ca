"""Figure 6: the vehicle mode (issue 16, item 7) on this machine.

* **Step**: the vehicle estimator's ``step`` (one 80 Hz frame of four wheel speeds, ACCEL_X and
  the brake, :func:`benchmarks.estimator_step.vehicle_runner`) beside the PI-EKF's
  ``predict + update`` on the paper run, interleaved in the same process.
* **Replay of a car log**: the four-wheel virtual ECU's ``car_dry_to_wet`` (60 s; WHEEL_SPEEDS
  and KINEMATICS at 80 Hz in the 2019 RAV4's DBC layout, the recording's 109 foreign ids, the
  truth frames: 1,543 frames/s), written by ``roadest-can ecu --log`` in a child process, replayed
  with the RAV4 map and the compact SUV profile (the default gateway config: 1 kHz ticks,
  RoadEstimate and RoadCondition every 10 ms). In this process, ``roadest_can.replay.replay``
  (building the core, the DBC included; not the interpreter's start): log seconds per CPU second
  (``time.process_time``, best of 3; the target, at least 500x) and per wall second; the real
  command in a child process (wall, start-up included); and the same command with the sources run
  interpreted (:func:`roadest_can.buildinfo.interpreted_copy`): the speed-up and whether the
  outputs (frames and CSV) are byte-identical. A 60 s log is a tenth start-up, and a user
  replays minutes to hours: the 500x target is judged on a 10-minute log (``car_dry_to_wet``'s
  drive ten times in a row, :func:`long_scenario`, written by ``roadest-can ecu``), its
  ``replay`` CPU with the start-up included, and the start-up (building the core: config,
  profile, map, both DBCs, gate, estimator, encoder; best of 5) is given apart, with the
  throughput without it.
* **Live**: the real :class:`~roadest_can.gateway.daemon.GatewayDaemon` in vehicle mode (RAV4
  map, compact SUV) on python-can's in-process ``virtual`` bus, a player thread sending the
  ``car_hil`` scenario's input frames on their own timestamps (WHEEL_SPEEDS and KINEMATICS at
  100 Hz as on a real car, BRAKE_MODULE 50 Hz, SPEED 20 Hz: 270 frames/s; foreign traffic is
  the kernel filter's on SocketCAN, see the live section for the virtual bus' cost of it). The
  player's bus is the gateway's only peer (it also records the gateway's frames), so the
  virtual bus deep-copies each of the gateway's frames once, as one other node would receive
  it. CPU share of one core: the CPU clocks of the gateway's two threads (the loop and the bus
  link's) from the loop's first tick (start-up excluded) to 0.3 s after the last input, over
  that wall time; the player's thread is not counted. The loop at 100 Hz (RoadEstimate's 10 ms
  cycle: what a car needs; target at most 2 %; median of 5 runs, each with the load average as
  it ended) and, for comparison, at the default 1 kHz. One more 100 Hz run with the loop's parts
  timed (:mod:`benchmarks.live_parts`: wake-up, python-can's receive and send calls, the link,
  the gate, the core's tick, the status file, the rest), which gives the share without the
  virtual bus's own calls too (on SocketCAN those are python-can's socket reads and writes).
"""

from __future__ import annotations

import dataclasses
import logging
import os
import shutil
import subprocess
import sys
import threading
import time
from pathlib import Path
from typing import Any

import can
import numpy as np
import yaml

from benchmarks.common import OUT_DIR, ROOT, paper_inputs, ratio, side_by_side
from benchmarks.estimator_step import _runner, build, vehicle_runner
from benchmarks.live_bench import _rss_kb, _thread_cpu_s
from benchmarks.live_parts import PartTimedDaemon, PartTimes
from benchmarks.profile_vehicle_replay import estimator_steps
from roadest_can.buildinfo import compiled_modules, interpreted_copy
from roadest_can.canlog import iter_log
from roadest_can.gateway.assembly import build_core
from roadest_can.gateway.config import GatewayConfig, load_gateway_config
from roadest_can.gateway.daemon import GatewayDaemon, apply_vehicle_flags
from roadest_can.gateway.vehicle_core import VehicleCore
from roadest_can.replay import replay
from roadest_can.resources import config_path, data_root
from roadest_can.vehicle.estimator import VehicleEstimator
from roadest_can.yamlfile import load_yaml

SIGNAL_MAP = "configs/signal_maps/toyota_rav4_2019.yaml"
VEHICLE = "compact_suv"
INPUT_IDS = (0xAA, 0x24, 0x226, 0xB4)  #: the RAV4 map's messages
ROAD_ESTIMATE_ID = 0x300
TARGET_X_REAL_TIME = 500.0
TARGET_CPU_SHARE = 0.02
#: minutes of car log for the replay's throughput (car_dry_to_wet's drive repeated)
LONG_LOG_CYCLES = 10


def vehicle_config(rate_hz: float | None = None) -> GatewayConfig:
    """configs/gateway.yaml with the RAV4 map and the compact SUV (``--signal-map``,
    ``--vehicle``), the loop at ``rate_hz`` if given."""
    config = apply_vehicle_flags(load_gateway_config(), VEHICLE, str(ROOT / SIGNAL_MAP))
    if rate_hz is not None:
        config = dataclasses.replace(config, loop=dataclasses.replace(config.loop, rate_hz=rate_hz))
    return config


def ecu_log(scenario: str, path: Path) -> dict[str, float]:
    """``roadest-can ecu --scenario NAME --log PATH`` in a child process."""
    started = time.perf_counter()
    subprocess.run(
        [sys.executable, "-m", "roadest_can", "ecu", "--scenario", scenario, "--log", str(path)],
        cwd=ROOT, check=True, capture_output=True, timeout=900,
    )  # fmt: skip
    frames = sum(1 for _ in iter_log(path))
    return {"generate_s": time.perf_counter() - started, "frames": frames}


def step_times(quick: bool) -> dict[str, Any]:
    samples = paper_inputs()[:1500] if quick else paper_inputs()
    run_vehicle, vehicle_steps = vehicle_runner(quick)
    best = side_by_side(
        {"vehicle_ekf": run_vehicle, "pi_ekf": _runner(build("pi_ekf"), samples)},
        2 if quick else 5,
    )
    vehicle_us = 1e6 * best["vehicle_ekf"] / vehicle_steps
    pi_us = 1e6 * best["pi_ekf"] / (len(samples) - 1)
    return {
        "vehicle_ekf_step_us": vehicle_us, "vehicle_ekf_steps": vehicle_steps,
        "pi_ekf_step_us": pi_us, "pi_ekf_steps": len(samples) - 1,
        "ratio_vehicle_to_pi_ekf": ratio(vehicle_us, pi_us),
        "vehicle_ekf_share_of_a_core_at_80hz": vehicle_us * 1e-6 * 80.0,
    }  # fmt: skip


def _cli_replay(log: Path, out: Path, csv: Path, interpreted: Path | None = None) -> float:
    env = dict(os.environ, ROADEST_CAN_DATA=str(data_root()))
    if interpreted is not None:
        env["PYTHONPATH"] = str(interpreted)
    started = time.perf_counter()
    subprocess.run(
        [sys.executable, "-m", "roadest_can", "replay", str(log), "--out", str(out),
         "--csv", str(csv), "--signal-map", str(ROOT / SIGNAL_MAP), "--vehicle", VEHICLE,
         "--quiet"],
        cwd=interpreted or ROOT, env=env, check=True, timeout=900,
    )  # fmt: skip
    return time.perf_counter() - started


def long_scenario(path: Path, cycles: int, duration_s: float | None = None) -> Path:
    """``car_dry_to_wet`` driven ``cycles`` times in a row (its driver's phases repeated, the
    road dry and wet in turns every 1.1 km, about one cycle's distance): a car log of
    ``cycles`` minutes (or ``duration_s``) for the replay's throughput, written as a scenario
    YAML at ``path``."""
    base = load_yaml(config_path("scenarios/car_dry_to_wet.yaml"))
    assert isinstance(base, dict)
    changes = [
        {"at": 700.0 + 1100.0 * k, "to": 1.6 if k % 2 == 0 else 1.0, "over": 20.0,
         "shape": "smooth"}
        for k in range(cycles)
    ]  # fmt: skip
    base.update(
        description=f"car_dry_to_wet's drive {cycles} times in a row (benchmarks/vehicle_bench.py)",
        duration_s=duration_s or float(base["duration_s"]) * cycles,
        driver=list(base["driver"]) * cycles,
        road={"along": "distance", "theta": {"start": 1.0, "changes": changes}},
    )
    path.write_text(yaml.safe_dump(base, sort_keys=False))
    return path


def _replay_cpu(log: Path, config: GatewayConfig, repeat: int) -> tuple[float, float, Any]:
    """Best of ``repeat`` CPU and wall seconds of ``replay`` (the core and DBCs built, the log
    read, the outputs written), and its report."""
    cpu_best = wall_best = float("inf")
    report = None
    logging.disable(logging.WARNING)  # the replay's rate-limited input warnings
    try:
        for _ in range(repeat):
            cpu0, wall0 = time.process_time(), time.perf_counter()
            report = replay(log, log.with_name(log.stem + "_est.log"), config)
            cpu_best = min(cpu_best, time.process_time() - cpu0)
            wall_best = min(wall_best, time.perf_counter() - wall0)
    finally:
        logging.disable(logging.NOTSET)
    return cpu_best, wall_best, report


def start_up_cpu(config: GatewayConfig, repeat: int = 5) -> float:
    """CPU s of what a replay does before its first frame: the core built (config, vehicle
    profile, signal map, the car's DBC and ours, gate, estimator, encoder); best of
    ``repeat``."""
    best = float("inf")
    for _ in range(repeat):
        cpu0 = time.process_time()
        build_core(config)
        best = min(best, time.process_time() - cpu0)
    return best


def estimator_alone_cpu(log: Path, config: GatewayConfig) -> float:
    """CPU s of the vehicle estimator's steps alone over ``log`` (gated beforehand, the other
    inputs held: :func:`benchmarks.profile_vehicle_replay.estimator_steps`), best of 2: the
    ceiling of the replay's speed whatever the reading, gate and outputs cost."""
    core = build_core(config)
    assert isinstance(core, VehicleCore)
    ids = {int(f["can_id"]) for f in core.gate.can_filters()}
    steps = estimator_steps(core.gate, list(iter_log(log, ids)))
    best = float("inf")
    for _ in range(2):
        estimator = VehicleEstimator(core.profile, core.estimator.config)
        cpu0 = time.process_time()
        for t_s, wheels, inputs in steps:
            estimator.step(t_s, wheels, inputs)
        best = min(best, time.process_time() - cpu0)
    return best


def long_replay_figures(quick: bool, config: GatewayConfig) -> dict[str, Any]:
    """The throughput on a long car log (10 minutes; 10 s in ``quick``), start-up apart."""
    cycles = 1 if quick else LONG_LOG_CYCLES
    scenario = long_scenario(OUT_DIR / f"car_long_{cycles}.yaml", cycles, 10.0 if quick else None)
    log = OUT_DIR / f"car_long_{cycles}.log"
    info = ecu_log(str(scenario), log)
    cpu, wall, report = _replay_cpu(log, config, 2 if quick else 3)
    start_s = start_up_cpu(config)
    log_s = report.log_duration_s
    x_cpu = log_s / cpu
    estimator_s = estimator_alone_cpu(log, config)
    return {
        "scenario": f"car_dry_to_wet x {cycles}", "log_s": log_s, **info,
        "frames_per_s_of_log": info["frames"] / log_s,
        "input_frames_accepted": report.accepted, "frames_out": report.frames_out,
        "replay_cpu_s": cpu, "replay_wall_s": wall,
        "x_real_time_cpu": x_cpu, "x_real_time_wall": log_s / wall,
        "start_up_cpu_s": start_s,
        "throughput_x_real_time_cpu": log_s / (cpu - start_s),
        "estimator_alone_cpu_s": estimator_s,
        "estimator_alone_x_real_time": log_s / estimator_s,
        "estimator_share_of_replay": estimator_s / cpu,
        "command_wall_s": _cli_replay(log, OUT_DIR / "car_long_cli.log", OUT_DIR / "car_long.csv"),
        "target": f">= {TARGET_X_REAL_TIME:.0f}x real time (replay CPU of the long log, its "
        "start-up included)",
        "target_met": x_cpu >= TARGET_X_REAL_TIME,
    }  # fmt: skip


def replay_figures(quick: bool) -> dict[str, Any]:
    scenario = "car_hil" if quick else "car_dry_to_wet"
    log = OUT_DIR / f"{scenario}.log"
    info = ecu_log(scenario, log)
    config = vehicle_config()
    cpu_best, wall_best, report = _replay_cpu(log, config, 3)
    log_s = report.log_duration_s
    pure = OUT_DIR / "interpreted-vehicle"
    shutil.rmtree(pure, ignore_errors=True)
    interpreted_copy(pure)
    outs = {k: (OUT_DIR / f"{scenario}_{k}.log", OUT_DIR / f"{scenario}_{k}.csv")
            for k in ("compiled", "interpreted")}  # fmt: skip
    compiled_wall = _cli_replay(log, *outs["compiled"])
    interpreted_wall = _cli_replay(log, *outs["interpreted"], interpreted=pure)
    identical = all(
        outs["compiled"][k].read_bytes() == outs["interpreted"][k].read_bytes() for k in (0, 1)
    )
    x_cpu = log_s / cpu_best
    return {
        "scenario": scenario, "log_s": log_s, **info,
        "frames_per_s_of_log": info["frames"] / log_s,
        "input_frames_accepted": report.accepted, "frames_out": report.frames_out,
        "replay_cpu_s": cpu_best, "replay_wall_s": wall_best,
        "x_real_time_cpu": x_cpu, "x_real_time_wall": log_s / wall_best,
        "command_wall_s": compiled_wall, "command_x_real_time": log_s / compiled_wall,
        "interpreted_command_wall_s": interpreted_wall,
        "compiled_speedup": ratio(interpreted_wall, compiled_wall),
        "compiled_modules": sum(compiled_modules().values()), "of_modules": len(compiled_modules()),
        "outputs_identical_compiled_vs_interpreted": identical,
        "start_up_cpu_s": start_up_cpu(config),
        "long": long_replay_figures(quick, config),
    }  # fmt: skip


class _CarSender(threading.Thread):
    """Plays ``frames`` (time-ordered ``can.Message`` s) on their own timestamps. Its bus is the
    gateway's only peer on the channel: it also records what the gateway sends (read after the
    run), so each of the gateway's frames is copied once, as for one other node on a real bus."""

    def __init__(self, channel: str, frames: list[can.Message]) -> None:
        super().__init__(name="bench-car-sender", daemon=True)
        self.bus = can.Bus(interface="virtual", channel=channel, receive_own_messages=False)
        self.frames = frames
        self.sent = 0
        self.elapsed_s = 0.0

    def run(self) -> None:
        t0 = self.frames[0].timestamp
        started = time.monotonic()
        for msg in self.frames:
            delay = started + (msg.timestamp - t0) - time.monotonic()
            if delay > 0:
                time.sleep(delay)
            self.bus.send(msg)
            self.sent += 1
        self.elapsed_s = time.monotonic() - started


def _input_frames(log: Path) -> list[can.Message]:
    return [
        can.Message(timestamp=f.timestamp, arbitration_id=f.arbitration_id,
                    is_extended_id=False, data=bytes(f.data))
        for f in iter_log(log, INPUT_IDS) if f.arbitration_id in INPUT_IDS
    ]  # fmt: skip


def _looping(daemon: GatewayDaemon) -> bool:
    """The daemon is in its loop (bus open, start-up done, a tick run): the CPU clocks start
    here, so the figures are the loop's, not the start-up's."""
    scheduler = daemon.scheduler
    return daemon.link is not None and scheduler is not None and scheduler.stats.ticks > 0


def live_once(
    frames: list[can.Message], rate_hz: float, tag: str, parts: bool = False
) -> dict[str, Any]:
    """One live run; ``parts``: with the loop's parts timed (:mod:`benchmarks.live_parts`,
    whose timer calls add to the total)."""
    channel = f"bench-car-{tag}-{time.monotonic_ns()}"
    base = vehicle_config(rate_hz)
    config = dataclasses.replace(
        base,
        bus=dataclasses.replace(base.bus, interface="virtual", channel=channel),
        loop=dataclasses.replace(base.loop, stats_interval_s=0.0),
        state=dataclasses.replace(base.state, file=None,
                                  status_file=str(OUT_DIR / f"car-status-{tag}.json")),
    )  # fmt: skip
    duration_s = frames[-1].timestamp - frames[0].timestamp
    sender = _CarSender(channel, frames)  # the gateway's one peer, from its first frame
    daemon_class = PartTimedDaemon if parts else GatewayDaemon
    daemon = daemon_class(config, max_runtime_s=duration_s + 5.0)
    loop = threading.Thread(target=daemon.run, name="gateway-loop", daemon=True)
    loop.start()
    deadline = time.monotonic() + 10.0
    while not _looping(daemon) and time.monotonic() < deadline:
        time.sleep(0.01)
    assert daemon.link is not None and daemon.link.thread is not None
    rx = daemon.link.thread
    loop_cpu0, rx_cpu0, wall0 = _thread_cpu_s(loop), _thread_cpu_s(rx), time.monotonic()
    if isinstance(daemon, PartTimedDaemon):
        daemon.parts = PartTimes()  # from here, as the CPU clocks
    sender.start()
    sender.join()
    time.sleep(0.3)  # the last frames through the loop
    loop_cpu1, rx_cpu1, wall1 = _thread_cpu_s(loop), _thread_cpu_s(rx), time.monotonic()
    breakdown = (
        daemon.breakdown(loop_cpu1 - loop_cpu0, wall1 - wall0)
        if isinstance(daemon, PartTimedDaemon)
        else None
    )
    gate = daemon.core.gate
    accepted, rejected = gate.accepted, gate.rejected
    lateness = daemon.scheduler.stats.summary() if daemon.scheduler else None
    daemon.stop_requested.set()
    loop.join(5.0)
    estimates = 0
    while (msg := sender.bus.recv(timeout=0)) is not None:
        estimates += msg.arbitration_id == ROAD_ESTIMATE_ID
    sender.bus.shutdown()
    wall = wall1 - wall0
    result: dict[str, Any] = {
        "loop_hz": rate_hz, "duration_s": duration_s,
        "input_hz_sent": sender.sent / sender.elapsed_s, "inputs_sent": sender.sent,
        "inputs_accepted": accepted, "rejected": rejected,
        "road_estimates_received": estimates,
        "cpu_share_of_one_core": (loop_cpu1 - loop_cpu0 + rx_cpu1 - rx_cpu0) / wall,
        "cpu_share_loop_thread": (loop_cpu1 - loop_cpu0) / wall,
        "cpu_share_link_thread": (rx_cpu1 - rx_cpu0) / wall,
        "loop_thread_cpu_s": loop_cpu1 - loop_cpu0,
        "load_average_1min": os.getloadavg()[0],
    }  # fmt: skip
    if lateness is not None:
        result["lateness_us"] = {
            "p50": lateness.p50_s * 1e6,
            "p99": lateness.p99_s * 1e6,
            "max": lateness.max_s * 1e6,
            "overruns": lateness.overruns,
        }
    if breakdown is not None:
        result["parts"] = breakdown
    return result


def live_figures(quick: bool) -> dict[str, Any]:
    log = OUT_DIR / "car_hil.log"
    ecu_log("car_hil", log)  # 1-2 s: always this checkout's scenario
    frames = _input_frames(log)
    if quick:
        frames = [m for m in frames if m.timestamp - frames[0].timestamp < 3.0]
    runs = [live_once(frames, 100.0, f"100-{k}") for k in range(1 if quick else 5)]
    at_1khz = live_once(frames, 1000.0, "1000")
    parts = live_once(frames, 100.0, "parts", parts=True)
    shares = [r["cpu_share_of_one_core"] for r in runs]
    median = float(np.median(shares))
    share = parts["parts"]["share_of_one_core"]
    return {
        "bus": "python-can virtual (in-process); the gateway's one peer is the player",
        "measured": "CPU clocks of the gateway's two threads (loop, bus link) from its first "
        "loop tick to 0.3 s after the last input; not the player's thread",
        "scenario": "car_hil",
        "loop_100hz_runs": runs,
        "cpu_share_loop_100hz_each": shares,
        "cpu_share_loop_100hz_median": median,
        "loop_1khz": at_1khz,
        "loop_100hz_parts": parts,
        "cpu_share_parts_run_without_bus_calls": parts["cpu_share_of_one_core"]
        - share["bus_recv"]
        - share["bus_send"],
        "memory_kb": _rss_kb(),
        "target": f"<= {TARGET_CPU_SHARE:.0%} of a core (median run, loop 100 Hz)",
        "target_met": median <= TARGET_CPU_SHARE,
    }


def run(quick: bool) -> dict[str, Any]:
    OUT_DIR.mkdir(parents=True, exist_ok=True)
    assert config_path("scenarios/car_hil.yaml").exists()
    return {
        "step": step_times(quick),
        "replay": replay_figures(quick),
        "live": live_figures(quick),
    }
