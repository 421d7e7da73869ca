"""The drive cycles of the check: cruise on dry, dry to wet, dry to snow, an ice patch, and a
drive of hard braking and traction on dry and wet. Surfaces change along the distance (the
rear axle meets a change a wheelbase after the front)."""

from __future__ import annotations

from foreign_car.car import Cycle, Phase

C, A, B = "cruise", "accel", "brake"

CYCLES = {
    # 90 s on dry asphalt, a hill (4 % up, 3 % down), gentle and firm but normal manoeuvres:
    # no low-friction claim may be OK here
    "cruise_dry": Cycle(
        "cruise_dry",
        22.0,
        (
            Phase(C, 27.0, 15.0),
            Phase(A, 1.0, 4.0),
            Phase(C, 30.0, 15.0),
            Phase(B, 2.0, 3.0),
            Phase(C, 25.0, 15.0),
            Phase(A, 2.0, 3.0),
            Phase(C, 28.0, 18.0),
            Phase(B, 3.5, 2.5),
            Phase(C, 20.0, 14.5),
        ),
        road=((0.0, "dry"),),
        grade=((0.0, 0.0), (700.0, 4.0), (1200.0, -3.0), (1700.0, 0.0)),
    ),  # fmt: skip
    # dry, then wet from 420 m: an ABS braking, a firm acceleration and a braking on the wet
    "dry_to_wet": Cycle(
        "dry_to_wet",
        20.0,
        (
            Phase(C, 22.0, 8.0),
            Phase(A, 2.0, 3.0),
            Phase(C, 27.0, 8.0),
            Phase(B, 8.0, 2.0),
            Phase(C, 20.0, 6.0),
            Phase(A, 3.0, 3.0),
            Phase(C, 26.0, 8.0),
            Phase(B, 5.0, 2.0),
            Phase(C, 22.0, 10.0),
        ),
        road=((0.0, "dry"), (420.0, "wet")),
    ),  # fmt: skip
    # dry, then snow from 380 m: traction control and ABS on the snow
    "dry_to_snow": Cycle(
        "dry_to_snow",
        18.0,
        (
            Phase(C, 20.0, 8.0),
            Phase(A, 2.0, 3.0),
            Phase(C, 24.0, 8.0),
            Phase(B, 4.0, 2.0),
            Phase(C, 17.0, 6.0),
            Phase(A, 2.5, 3.0),
            Phase(C, 20.0, 8.0),
            Phase(B, 3.0, 2.0),
            Phase(C, 18.0, 10.0),
        ),
        road=((0.0, "dry"), (380.0, "snow")),
    ),  # fmt: skip
    # dry, 200 m of ice from 340 m (an ABS braking and traction control on it), dry after
    "ice_patch": Cycle(
        "ice_patch",
        18.0,
        (
            Phase(C, 20.0, 8.0),
            Phase(B, 3.0, 2.0),
            Phase(C, 18.0, 10.0),
            Phase(B, 3.0, 2.0),
            Phase(C, 14.0, 3.0),
            Phase(A, 2.0, 3.0),
            Phase(C, 16.0, 6.0),
            Phase(A, 2.0, 3.0),
            Phase(C, 20.0, 8.0),
        ),
        road=((0.0, "dry"), (340.0, "ice"), (540.0, "dry")),
    ),  # fmt: skip
    # hard braking (ABS) and traction on dry, then on wet from 600 m, then dry from 1100 m
    "braking_traction": Cycle(
        "braking_traction",
        20.0,
        (
            Phase(C, 22.0, 5.0),
            Phase(B, 9.0, 1.5),
            Phase(C, 18.0, 4.0),
            Phase(A, 3.5, 3.0),
            Phase(C, 24.0, 8.0),
            Phase(B, 8.0, 1.5),
            Phase(C, 18.0, 4.0),
            Phase(A, 3.5, 3.0),
            Phase(C, 24.0, 6.0),
            Phase(B, 6.0, 1.5),
            Phase(C, 22.0, 12.0),
            Phase(A, 2.5, 3.0),
            Phase(C, 24.0, 6.0),
        ),
        road=((0.0, "dry"), (600.0, "wet"), (1100.0, "dry")),
    ),  # fmt: skip
}
