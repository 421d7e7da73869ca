"""The estimator's typed config: groups per estimator, the flat keys of earlier configs, the
registry of factories and the one default kind."""

from __future__ import annotations

import pytest

from roadest_can.errors import ConfigError
from roadest_can.estimators.config import (
    FACTORIES,
    FLAT_KEYS,
    EstimatorConfig,
    Sensitivity,
    make_estimator,
)
from roadest_can.estimators.kinds import DEFAULT_KIND, ONE_WHEEL_KINDS, EstimatorKind
from roadest_can.gateway.config import load_gateway_config
from roadest_can.physics.params import load_vehicle_params
from roadest_can.typed_config import as_mapping
from roadest_can.vehicle.estimator import VehicleEkfConfig, VehicleEstimator
from roadest_can.vehicle.profile import load_vehicle_profile

P = load_vehicle_params()


def test_every_kind_has_a_factory_that_builds_its_own_estimator():
    assert set(FACTORIES) == set(EstimatorKind)
    assert set(ONE_WHEEL_KINDS) == set(EstimatorKind) - {EstimatorKind.VEHICLE_EKF}
    for kind in ONE_WHEEL_KINDS:
        assert make_estimator(EstimatorConfig(kind), P).name == kind.value
    profile = load_vehicle_profile("compact_suv")
    config = VehicleEkfConfig(grid_points=9)
    vehicle = make_estimator(config, profile)
    assert isinstance(vehicle, VehicleEstimator)
    assert (vehicle.profile, vehicle.config) == (profile, config)


def test_each_typed_config_holds_only_its_own_kinds():
    with pytest.raises(ConfigError, match="vehicle_ekf is the vehicle estimator's"):
        EstimatorConfig(EstimatorKind.VEHICLE_EKF)
    with pytest.raises(ConfigError, match="expected vehicle_ekf, got pi_ekf"):
        VehicleEkfConfig(kind=EstimatorKind.PI_EKF)


def test_the_default_kind_is_the_shipped_configs():
    assert EstimatorConfig().kind is DEFAULT_KIND
    assert load_gateway_config().estimator.kind is DEFAULT_KIND


def test_flat_keys_of_earlier_configs_set_the_groups_that_read_them():
    flat = EstimatorConfig.from_mapping(
        {"kind": "adaptive_ekf", "K_I": 0.02, "sensitivity": "paper", "q_theta": 0.01,
         "p_theta0": 0.004, "adaptive_gate": 3.0, "adaptive_window_s": 0.1, "adaptive_q_max": 0.2}
    )  # fmt: skip
    grouped = EstimatorConfig.from_mapping(
        {
            "kind": "adaptive_ekf",
            "pi_ekf": {"K_I": 0.02, "sensitivity": "paper", "q_theta": 0.01},
            "augmented_ekf": {"q_theta": 0.01, "p_theta0": 0.004},
            "adaptive_ekf": {"q_theta": 0.01, "p_theta0": 0.004, "gate": 3.0, "window_s": 0.1,
                             "q_max": 0.2},
        }
    )  # fmt: skip
    assert flat == grouped
    assert flat.pi_ekf.sensitivity is Sensitivity.PAPER and flat.adaptive_ekf.gate == 3.0
    assert flat.change == EstimatorConfig().change  # change_ekf has its own q_theta and p_theta0


def test_every_flat_key_names_an_existing_group_field():
    fields = as_mapping(EstimatorConfig())
    for targets in FLAT_KEYS.values():
        for target in targets:
            group, name = target.split(".")
            assert name in fields[group], target


@pytest.mark.parametrize(
    ("mapping", "item", "problem"),
    [
        ({"K_I": -1.0}, "estimator.K_I", "must be > 0"),
        ({"adaptive_window_s": 0.0}, "estimator.adaptive_window_s", "must be > 0"),
        ({"pi_ekf": {"K_I": -1.0}}, "estimator.pi_ekf.K_I", "must be > 0"),
        ({"change": {"jump_variance": -0.1}}, "estimator.change.jump_variance", "must be >= 0"),
        ({"passivity": {"gamma": 0.0}}, "estimator.passivity.gamma", "must be > 0, got 0.0"),
        ({"q_theta": 0.1, "pi_ekf": {"q_theta": 0.2}}, "estimator.q_theta", "given twice"),
        ({"kind": "ukf"}, "estimator.kind", "'ukf' is not one of: change_ekf, pi_ekf"),
        ({"pi_ekf": {"sensitivity": "x"}}, "estimator.pi_ekf.sensitivity", "is not one of"),
        ({"adaptive_ekf": {"gates": 1}}, "estimator.adaptive_ekf.gates", "unknown key"),
        ({"pi_ekf": 3}, "estimator.pi_ekf", "expected a mapping"),
    ],
)
def test_errors_name_the_key_as_written(mapping, item, problem):
    with pytest.raises(ConfigError) as caught:
        EstimatorConfig.from_mapping(mapping, "gw.yaml", "estimator")
    assert caught.value.source == "gw.yaml" and caught.value.item == item
    assert problem in caught.value.problem


def test_the_gateway_config_parses_the_estimator_section_once(tmp_path):
    path = tmp_path / "gw.yaml"
    path.write_text("estimator:\n  kind: pi_ekf\n  K_I: 0.02\n")
    config = load_gateway_config(path)
    assert config.estimator == EstimatorConfig(EstimatorKind.PI_EKF).with_pi_ekf(K_I=0.02)
    path.write_text("estimator:\n  kind: vehicle_ekf\n  grid_points: 24\n")
    config = load_gateway_config(path)
    assert config.estimator == VehicleEkfConfig(grid_points=24)
    assert config.estimator.kind is EstimatorKind.VEHICLE_EKF
    path.write_text("estimator:\n  kind: vehicle_ekf\n  grid_points: 4\n")
    with pytest.raises(ConfigError, match=r"gw.yaml: estimator.grid_points: must be >= 8"):
        load_gateway_config(path)
    path.write_text("estimator:\n  kind: vehicle_ekf\n  change: {}\n")  # a one-wheel group
    with pytest.raises(ConfigError, match=r"gw.yaml: estimator.change: unknown key"):
        load_gateway_config(path)
