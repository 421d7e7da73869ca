"""The one-wheel gateway clamps theta to the vehicle profile's physical range."""

from __future__ import annotations

import dataclasses

import pytest

from roadest_can.errors import ConfigError
from roadest_can.estimators.config import EstimatorConfig, physical_theta_bounds
from roadest_can.gateway.assembly import build_core
from roadest_can.gateway.config import load_gateway_config
from roadest_can.gateway.core import GatewayCore
from roadest_can.resources import config_path
from roadest_can.vehicle.profile import load_vehicle_profile


@pytest.mark.parametrize("vehicle", [None, "vehicle.yaml"])
def test_the_default_wheel_gets_the_paper_wheel_range(vehicle: str | None) -> None:
    config = load_gateway_config()
    if vehicle is not None:
        config = dataclasses.replace(config, vehicle=str(config_path(vehicle)))
    core = build_core(config)
    assert isinstance(core, GatewayCore) and core.monitor is not None
    want = load_vehicle_profile("paper_wheel").theta_range
    assert want[0] > 0.3  # physical: mu_max = mu_s / theta at most about 1.2
    assert core.estimator.theta_bounds == want == core.monitor.theta_bounds  # type: ignore[attr-defined]


def test_bounds_are_the_intersection_and_must_overlap() -> None:
    cfg = EstimatorConfig(theta_bounds=(0.5, 3.0))
    assert physical_theta_bounds(cfg, (0.8, 10.0)).theta_bounds == (0.8, 3.0)
    assert physical_theta_bounds(cfg, None) is cfg
    with pytest.raises(ConfigError, match="theta_bounds"):
        physical_theta_bounds(EstimatorConfig(theta_bounds=(0.3, 0.7), theta0=0.5), (0.8, 10.0))
