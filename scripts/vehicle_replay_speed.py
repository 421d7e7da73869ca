"""Replay speed of a car log: 80 Hz RAV4-layout inputs plus the real car's foreign traffic.

    .venv/bin/python scripts/vehicle_replay_speed.py [--seconds 60]

Writes a candump log: the compact_suv drive of tests/vehicle (roadest_can.experiments.car_drive,
dry road) encoded as WHEEL_SPEEDS, KINEMATICS, BRAKE_MODULE and SPEED at 80 Hz each, merged
with every other frame of the shared RAV4 recording (its foreign traffic, about 530 frames/s,
looped); then replays it with the RAV4 map and reports CPU time (time.process_time) and wall
time. The issue's target is 500x real time.
"""

from __future__ import annotations

import argparse
import logging
import sys
import tempfile
import time
from pathlib import Path

from roadest_can.canlog import CandumpWriter, iter_log
from roadest_can.experiments.car_drive import drive
from roadest_can.gateway.config import load_gateway_config
from roadest_can.gateway.daemon import apply_vehicle_flags
from roadest_can.replay import replay
from roadest_can.resources import data_root
from roadest_can.vehicle.profile import load_vehicle_profile

sys.path.insert(0, str(data_root() / "tests" / "vehicle"))
from drive_helpers import cycle  # noqa: E402
from rav4_bus import MAP, Rav4Bus  # noqa: E402

REAL = data_root() / "data" / "rav4_2019" / "2020-02-03-14-31-11_rav4_2019.candump.log"
INPUT_IDS = {0xAA, 0x24, 0x226, 0xB4}


def write_log(path: Path, seconds: float) -> int:
    foreign = [f for f in iter_log(REAL, None) if f.arbitration_id not in INPUT_IDS]
    t0 = foreign[0].timestamp
    span = foreign[-1].timestamp - t0
    bus = Rav4Bus()
    frames = []
    for s in drive(load_vehicle_profile("compact_suv"), cycle, lambda t: 1.0, seconds, seed=0):
        frames.extend(bus.frames(s))
    loops = int(seconds // span) + 1
    for k in range(loops):
        for f in foreign:
            t = f.timestamp - t0 + k * span
            if t < seconds:
                frames.append(f.to_message(t) if hasattr(f, "to_message") else _copy(f, t))
    frames.sort(key=lambda m: m.timestamp)
    with CandumpWriter(path, "can0") as out:
        for m in frames:
            out.write(m)
    return len(frames)


def _copy(frame, t_s: float):  # type: ignore[no-untyped-def]
    import can

    return can.Message(timestamp=t_s, arbitration_id=frame.arbitration_id,
                       is_extended_id=frame.is_extended_id, data=bytes(frame.data))  # fmt: skip


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=60.0)
    args = parser.parse_args()
    logging.disable(logging.WARNING)
    config = apply_vehicle_flags(load_gateway_config(), "compact_suv", str(MAP))
    with tempfile.TemporaryDirectory() as tmp:
        log = Path(tmp) / "car.log"
        n = write_log(log, args.seconds)
        cpu = time.process_time()
        report = replay(log, Path(tmp) / "out.log", config)
        cpu = time.process_time() - cpu
    print(f"{n} frames ({n / args.seconds:.0f}/s), {args.seconds:.0f} s of log")
    print(report.summary())
    print(f"CPU {cpu:.2f} s: {report.log_duration_s / cpu:.0f}x real time by CPU; "
          f"wall {report.wall_s:.2f} s: {report.speedup:.0f}x")  # fmt: skip
    return 0


if __name__ == "__main__":
    sys.exit(main())
