"""What a vehicle-mode tick costs in a tight loop and after a sleep, on this machine.

The vehicle core (RAV4 map, compact SUV) runs the ``car_hil`` scenario's input frames (the log of
``benchmarks/vehicle_bench.py``, made if missing) at 100 ticks per second of log: the gate
(``on_frame`` for the frames up to the tick) and the core's ``tick`` timed on the thread's CPU
clock, first back to back, then with a sleep before each tick as the live loop has (no bus, no
daemon). The difference is what a tick pays for starting cold (caches and TLBs refilled after
the thread slept while other work ran) rather than for its own instructions
(docs/performance.md, "Live, vehicle mode"). The core's tick is also given apart for the ticks
that update the theta grid (one in five) and the others, and beside them a fixed arithmetic
loop that touches almost no memory, timed the same way (if it grew as much after a sleep, the
growth would be the wake-up's, whatever a tick touches; it does not)::

    .venv/bin/python benchmarks/profile_vehicle_ticks.py [--sleep-ms 10 1 0.1]
"""

from __future__ import annotations

import argparse
import logging
import sys
import time
from dataclasses import dataclass
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from benchmarks.common import OUT_DIR  # noqa: E402
from benchmarks.vehicle_bench import _input_frames, ecu_log, vehicle_config  # noqa: E402
from roadest_can.gateway.assembly import build_core  # noqa: E402
from roadest_can.gateway.vehicle_core import VehicleCore  # noqa: E402

TICK_S = 0.01


@dataclass
class TickTimes:
    """CPU µs a tick: the gate, the core's tick, and the core's tick split into the ticks
    that updated the theta grid (every ``theta_update_s``, 50 ms: one tick in five) and the
    others."""

    gate_us: float
    core_us: float
    core_grid_us: float
    core_other_us: float
    grid_ticks: int
    ticks: int


def per_tick_us(sleep_s: float) -> TickTimes:
    """CPU µs a tick over the whole log, sleeping ``sleep_s`` before each tick."""
    log = OUT_DIR / "car_hil.log"
    if not log.exists():
        OUT_DIR.mkdir(parents=True, exist_ok=True)
        ecu_log("car_hil", log)
    frames = _input_frames(log)
    core = build_core(vehicle_config(100.0))
    assert isinstance(core, VehicleCore)
    grid = core.estimator._grid
    gate_s = grid_s = other_s = 0.0
    ticks = grid_ticks = k = 0
    t = frames[0].timestamp
    while t < frames[-1].timestamp:
        t += TICK_S
        if sleep_s:
            time.sleep(sleep_s)
        weights = grid.weights  # a grid update replaces the array
        t0 = time.thread_time()
        while k < len(frames) and frames[k].timestamp <= t:
            core.on_frame(frames[k])
            k += 1
        t1 = time.thread_time()
        core.tick(t)
        t2 = time.thread_time()
        gate_s += t1 - t0
        if grid.weights is not weights:
            grid_s += t2 - t1
            grid_ticks += 1
        else:
            other_s += t2 - t1
        ticks += 1
    others = max(ticks - grid_ticks, 1)
    return TickTimes(
        1e6 * gate_s / ticks,
        1e6 * (grid_s + other_s) / ticks,
        1e6 * grid_s / max(grid_ticks, 1),
        1e6 * other_s / others,
        grid_ticks,
        ticks,
    )


def _small_work(n: int = 2000) -> int:
    total = 0
    for i in range(n):
        total += i * i
    return total


def small_footprint_us(sleep_s: float, ticks: int = 300) -> float:
    """CPU µs of a fixed arithmetic loop (a few cache lines of code and data, no numpy, no
    allocation) timed as the ticks above, after a sleep of ``sleep_s``: what waking costs a
    tick that touches almost nothing (the reference for the vehicle tick's growth)."""
    spent = 0.0
    for _ in range(ticks):
        if sleep_s:
            time.sleep(sleep_s)
        t0 = time.thread_time()
        _small_work()
        spent += time.thread_time() - t0
    return 1e6 * spent / ticks


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sleep-ms", type=float, nargs="*", default=[10.0, 1.0, 0.1])
    args = parser.parse_args(argv)
    logging.disable(logging.WARNING)  # the scenario's rate-limited input warnings
    for sleep_ms in [0.0, *args.sleep_ms]:
        times = per_tick_us(sleep_ms * 1e-3)
        label = "back to back" if sleep_ms == 0 else f"after a {sleep_ms:g} ms sleep"
        print(
            f"{label:>24}: gate {times.gate_us:6.1f} µs a tick, core tick {times.core_us:6.1f} "
            f"µs (with a grid update {times.core_grid_us:6.1f} µs, {times.grid_ticks} of "
            f"{times.ticks} ticks; without {times.core_other_us:6.1f} µs); a small loop "
            f"{small_footprint_us(sleep_ms * 1e-3):6.1f} µs"
        )
    return 0


if __name__ == "__main__":
    sys.exit(main())
