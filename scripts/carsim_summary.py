"""What a four-wheel virtual ECU log holds: rates, bus load and the truth's phases.

    roadest-can ecu --scenario car_dry_to_wet --log out.log
    python scripts/carsim_summary.py out.log

Reads the log back (cantools, both DBCs) and prints one line per scenario fact that
docs/carsim.md quotes: frames and frames per second (the car's own, the foreign, the truth),
seconds per true road class, seconds excited, with ABS, with traction control and braking, the
speed range, and the largest true slip.
"""

from __future__ import annotations

import sys
from collections import Counter

from roadest_can.canlog import iter_log
from roadest_can.carsim import frames as fr
from roadest_can.protocol.codec import decode_frame
from roadest_can.vehicle.road_class import RoadClass

OURS = {fr.WHEEL_SPEEDS_ID, fr.KINEMATICS_ID, fr.BRAKE_MODULE_ID, fr.SPEED_ID, fr.ENG2F41_ID}
TRUTH = {fr.SIM_TRUTH_ID, fr.SIM_TRUTH_CAR_ID, fr.SIM_TRUTH_TYRE_ID}


def main() -> int:
    path = sys.argv[1]
    counts: Counter[str] = Counter()
    classes: Counter[str] = Counter()
    flags: Counter[str] = Counter(
        {k: 0 for k in ("excited", "abs_active", "tcs_active", "braking")}
    )
    speeds: list[float] = []
    worst_slip = 0.0
    t0 = t1 = None
    truth_period = 0.01
    for frame in iter_log(path):
        t0 = frame.timestamp if t0 is None else t0
        t1 = frame.timestamp
        frame_id = frame.arbitration_id
        kind = "car" if frame_id in OURS else "truth" if frame_id in TRUTH else "foreign"
        counts[kind] += 1
        if frame_id == fr.SIM_TRUTH_CAR_ID:
            _, values = decode_frame(frame)  # type: ignore[arg-type]
            classes[RoadClass(int(values["road_class"])).name] += 1
            speeds.append(values["v_fine"])
            for key in ("abs_active", "tcs_active", "braking"):
                flags[key] += int(values[key])
        elif frame_id == fr.SIM_TRUTH_TYRE_ID:
            _, values = decode_frame(frame)  # type: ignore[arg-type]
            flags["excited"] += int(values["excited"])
            slips = [abs(values[f"slip_{w}"]) for w in ("fl", "fr", "rl", "rr")]
            worst_slip = max(worst_slip, *slips)
    assert t0 is not None and t1 is not None
    span = t1 - t0
    total = sum(counts.values())
    print(f"{path}: {span:.1f} s, {total} frames ({total / span:.0f}/s): car "
          f"{counts['car'] / span:.0f}/s, foreign {counts['foreign'] / span:.0f}/s, "
          f"truth {counts['truth'] / span:.0f}/s")  # fmt: skip
    print("true class: " + ", ".join(
        f"{c.name} {classes[c.name] * truth_period:.1f} s" for c in RoadClass
    ))  # fmt: skip
    seconds = {k: v * truth_period for k, v in flags.items()}
    print(
        f"excited {seconds['excited']:.1f} s, ABS {seconds['abs_active']:.1f} s, "
        f"TCS {seconds['tcs_active']:.1f} s, braking {seconds['braking']:.1f} s; "
        f"speed {min(speeds) * 3.6:.0f}-{max(speeds) * 3.6:.0f} km/h; "
        f"largest |slip| {worst_slip:.3f}"
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
