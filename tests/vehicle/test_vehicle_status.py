"""Honest status on simulated roads (the car of tests/vehicle/drive_helpers.py, RAV4 layout).

The simulator is ``roadest_can.experiments.car_drive`` (quasi-static LuGre per wheel, seeded
noise), not the four-wheel ECU; the road classes are those of ``roadest_can.vehicle.road_class``.
"""

from __future__ import annotations

import pytest
from drive_helpers import run_core

from roadest_can.protocol.status import Status
from roadest_can.vehicle.road_class import RoadClass, classify_theta

ORDER = [c.name for c in RoadClass]


def test_dry_road_is_never_low_friction_with_status_ok() -> None:
    run = run_core(1.0, 28.0, seed=3)
    counts = run.count()
    # +1.5 / -2.5 m/s^2 do not tell dry from wet with the 13-point stiffness nuisance (with 5
    # points this drive's tyre, exactly the profile's, sat on a grid point and dry was OK 5 %
    # of the time): the status must then not be OK with any other class either
    assert sum(n for (status, _), n in counts.items() if status == "OK") == counts[("OK", "DRY")]
    assert all(c == "DRY" for _, s, c, _, _ in run.rows if s is Status.OK)
    cruise = [s for t, s, _, _, _ in run.rows if 0.5 < t % 14.0 < 2.0 and t > 14]
    assert Status.OK not in cruise or all(
        c == "DRY" for t, s, c, _, _ in run.rows if s is Status.OK
    )
    # v_est within 1 % (RMS, relative) of the true speed
    rel = [(v - vt) / vt for _, _, _, v, vt in run.rows if vt > 1.0]
    assert (sum(r * r for r in rel) / len(rel)) ** 0.5 < 0.01


@pytest.mark.parametrize("theta", [1.6, 3.0, 6.0])
def test_slippery_roads_ok_only_within_one_class(theta: float) -> None:
    truth = classify_theta(theta, 1.0).name
    run = run_core(theta, 28.0, seed=4)
    ok = [c for _, s, c, _, _ in run.rows if s is Status.OK]
    assert all(abs(ORDER.index(c) - ORDER.index(truth)) <= 1 for c in ok)
    # and never "dry, OK" on a slippery road
    assert "DRY" not in ok


def test_ice_found_within_seconds_of_excitation() -> None:
    run = run_core(6.0, 14.0, seed=5)
    first = next(t for t, s, c, _, _ in run.rows if s is Status.OK and c == "ICE")
    assert first < 2.0 + 4.0  # before the end of the first acceleration phase
