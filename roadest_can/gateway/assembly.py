"""Builds the gateway core from a validated config: the one place live and replay share."""

from __future__ import annotations

from pathlib import Path

from roadest_can.estimators.config import EstimatorConfig, make_estimator
from roadest_can.gateway.config import GatewayConfig
from roadest_can.gateway.core import GatewayCore
from roadest_can.gateway.inputs import build_gate
from roadest_can.physics.params import load_vehicle_params


def build_core(config: GatewayConfig) -> GatewayCore:
    """Vehicle parameters, estimator, input gate and encoder, all validated (ConfigError)."""
    vehicle = config.vehicle
    if (
        vehicle is not None
        and not Path(vehicle).is_absolute()
        and not config.source.startswith("<")
    ):
        vehicle = str(Path(config.source).parent / vehicle)
    params = load_vehicle_params(vehicle)
    estimator_config = EstimatorConfig.from_mapping(config.estimator, f"{config.source}: estimator")
    estimator = make_estimator(estimator_config, params)
    gate = build_gate(config.inputs, config.source)
    return GatewayCore(gate, estimator, params, config.outputs)
