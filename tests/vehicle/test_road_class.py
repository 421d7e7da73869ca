"""Road classes from mu_max = mu_s / theta: thresholds in one place."""

from __future__ import annotations

import pytest

from roadest_can.vehicle.road_class import RoadClass, classify_mu, classify_theta, theta_band


@pytest.mark.parametrize(
    ("mu", "expected"),
    [
        (1.2, RoadClass.DRY),
        (0.8, RoadClass.DRY),
        (0.79, RoadClass.WET),
        (0.5, RoadClass.WET),
        (0.4, RoadClass.SNOW),
        (0.25, RoadClass.SNOW),
        (0.17, RoadClass.ICE),
        (0.0, RoadClass.ICE),
    ],
)
def test_classify_mu(mu: float, expected: RoadClass) -> None:
    assert classify_mu(mu) is expected


def test_theta_band_round_trips() -> None:
    mu_s = 1.0
    for road_class in RoadClass:
        lo, hi = theta_band(road_class, mu_s)
        mid = (lo + hi) / 2 if hi != float("inf") else lo * 2
        probe = mid if lo > 0 else hi / 2
        assert classify_theta(probe, mu_s) is road_class
    with pytest.raises(ValueError):
        classify_theta(0.0, mu_s)


def test_codes_are_distinct() -> None:
    assert sorted(c.value for c in RoadClass) == [0, 1, 2, 3]
