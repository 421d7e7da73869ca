"""Builds the gateway core from a validated config: the one place live and replay share."""

from __future__ import annotations

from pathlib import Path

from roadest_can.errors import ConfigError
from roadest_can.estimators.config import (
    EstimatorConfig,
    make_estimator,
    make_monitor,
    physical_theta_bounds,
)
from roadest_can.gateway.config import GatewayConfig
from roadest_can.gateway.core import GatewayCore
from roadest_can.gateway.inputs import build_gate, resolve_signal_map
from roadest_can.gateway.vehicle_core import VehicleCore
from roadest_can.physics.params import VehicleParams, load_vehicle_params
from roadest_can.protocol.signal_map import VehicleSignalMap
from roadest_can.resources import config_path
from roadest_can.typed_config import load_yaml
from roadest_can.vehicle.profile import (
    VehicleProfile,
    load_vehicle_profile,
    profile_from_mapping,
    vehicle_profile_path,
)


def _relative(config: GatewayConfig, path: str) -> str:
    if (
        Path(path).is_absolute()
        or config.source.startswith("<")
        or not path.endswith((".yaml", ".yml"))
    ):
        return path
    return str(Path(config.source).parent / path)


def one_wheel_params(vehicle: str | None) -> VehicleParams:
    """``configs/vehicle.yaml`` (or the one-wheel YAML given), or one wheel of a vehicle
    profile (a profile name, or a YAML with ``mass_kg``): its first driven wheel."""
    if vehicle is None:
        return load_vehicle_params(None)
    path = vehicle_profile_path(vehicle)
    mapping = load_yaml(path)
    if isinstance(mapping, dict) and "mass_kg" in mapping:
        profile = profile_from_mapping(mapping, path)
        return profile.wheel_params(profile.driven_wheels()[0])
    return load_vehicle_params(path)


def one_wheel_theta_range(vehicle: str | None) -> tuple[float, float] | None:
    """The physical theta range of the one-wheel model: the profile's ``theta_range`` (the
    default ``configs/vehicle.yaml``, named or not, is the ``paper_wheel`` profile's wheel),
    None for a one-wheel parameter YAML of another rig (then ``estimator.theta_bounds`` alone)."""
    default = config_path("vehicle.yaml")
    if vehicle is None or (Path(vehicle).exists() and Path(vehicle).samefile(default)):
        return load_vehicle_profile("paper_wheel").theta_range
    path = vehicle_profile_path(vehicle)
    mapping = load_yaml(path)
    if isinstance(mapping, dict) and "mass_kg" in mapping:
        return profile_from_mapping(mapping, path).theta_range
    return None


def build_core(config: GatewayConfig) -> GatewayCore | VehicleCore:
    """Vehicle parameters, estimator, input gate and encoder, all validated (ConfigError).

    A vehicle map (per-wheel inputs) gets the vehicle estimator and :class:`VehicleCore`
    with the profile named by ``vehicle:`` of the config (or ``--vehicle``), else by the map.
    """
    vehicle = None if config.vehicle is None else _relative(config, config.vehicle)
    signal_map = resolve_signal_map(config.inputs, config.source)
    if isinstance(signal_map, VehicleSignalMap):
        return _build_vehicle_core(config, signal_map, vehicle)
    if not isinstance(config.estimator, EstimatorConfig):
        raise ConfigError(
            config.source,
            "estimator.kind",
            f"{config.estimator.kind.value} needs a vehicle signal map (inputs.signal_map)",
        )
    params = one_wheel_params(vehicle)
    source = f"{config.source}: estimator"
    estimator_config = physical_theta_bounds(
        config.estimator, one_wheel_theta_range(vehicle), source
    )
    estimator = make_estimator(estimator_config, params)
    bounds = estimator_config.theta_bounds
    monitor = make_monitor(estimator_config, (bounds[0], bounds[1]))
    gate = build_gate(config.inputs, config.source)
    return GatewayCore(gate, estimator, params, config.outputs, monitor=monitor)


def _build_vehicle_core(
    config: GatewayConfig, signal_map: VehicleSignalMap, vehicle: str | None
) -> VehicleCore:
    from roadest_can.gateway.inputs import build_vehicle_gate
    from roadest_can.vehicle.estimator import WHEEL_KIND, VehicleEkfConfig

    name = vehicle or signal_map.vehicle or "compact_suv"
    profile: VehicleProfile = load_vehicle_profile(name)
    # a one-wheel estimator's section (the default config's) does not apply to a vehicle map
    estimator_config = (
        config.estimator if isinstance(config.estimator, VehicleEkfConfig) else VehicleEkfConfig()
    )
    estimator = make_estimator(estimator_config, profile)
    radius = {kind: profile.wheel_radius(wheel) for wheel, kind in WHEEL_KIND.items()}
    gate = build_vehicle_gate(config.inputs, config.source, signal_map, radius.__getitem__)
    return VehicleCore(gate, estimator, profile, config.outputs)
