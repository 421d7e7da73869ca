"""Shared pieces of the benchmarks: machine facts, timing, the paper scenario's frames."""

from __future__ import annotations

import functools
import os
import platform
import sys
import time
from collections.abc import Callable
from importlib import metadata
from pathlib import Path

import can

from roadest_can.cli import version_text
from roadest_can.ecu.traffic import generate
from roadest_can.physics.params import VehicleParams, load_vehicle_params
from roadest_can.physics.scenario import load_scenario
from roadest_can.protocol.codec import decode_frame
from roadest_can.protocol.dbc import frame_id

ROOT = Path(__file__).resolve().parent.parent
OUT_DIR = ROOT / "benchmarks" / "out"
SCENARIO = "paper"


def machine_info() -> dict[str, object]:
    """CPU model, cores, python and library versions, load average at the start."""
    model = platform.processor() or "unknown"
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                model = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    versions = {}
    for dist in ("python-can", "cantools", "numpy", "filterpy", "mypy"):
        try:
            versions[dist] = metadata.version(dist)
        except metadata.PackageNotFoundError:
            versions[dist] = None
    return {
        "cpu_model": model,
        "cores": os.cpu_count(),
        "python": sys.version.split()[0],
        "platform": platform.platform(),
        "load_average_1_5_15": list(os.getloadavg()),
        "versions": versions,
        "roadest_can": version_text(),  # how many hot-path modules run compiled (mypyc)
    }


def best_of(fn: Callable[[], object], repeat: int) -> float:
    """Smallest wall time of ``repeat`` calls of ``fn`` [s] (the least disturbed run)."""
    best = float("inf")
    for _ in range(repeat):
        started = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - started)
    return best


def side_by_side(fns: dict[str, Callable[[], object]], repeat: int) -> dict[str, float]:
    """Best time of each function, the runs interleaved so load spikes hit all of them alike."""
    best = dict.fromkeys(fns, float("inf"))
    for _ in range(repeat):
        for name, fn in fns.items():
            started = time.perf_counter()
            fn()
            best[name] = min(best[name], time.perf_counter() - started)
    return best


@functools.cache
def vehicle() -> VehicleParams:
    return load_vehicle_params()


@functools.cache
def paper_frames() -> tuple[can.Message, ...]:
    """Every frame of one run of the paper scenario (12 s at 1 kHz), from the virtual ECU."""
    return tuple(generate(load_scenario(SCENARIO), vehicle()))


@functools.cache
def paper_inputs() -> tuple[tuple[float, float, float], ...]:
    """``(t_s, torque_nm, omega_rad_s)`` per input sample of the paper run (decoded frames)."""
    torque: dict[float, float] = {}
    omega: dict[float, float] = {}
    for msg in paper_frames():
        if msg.arbitration_id in (frame_id("WheelSpeed"), frame_id("WheelTorque")):
            name, values = decode_frame(msg)
            (omega if name == "WheelSpeed" else torque)[msg.timestamp] = values[
                "omega" if name == "WheelSpeed" else "torque"
            ]
    return tuple((t, torque[t], omega[t]) for t in sorted(omega) if t in torque)


def ratio(value: float, baseline: float) -> float:
    return value / baseline if baseline > 0 else float("inf")
