"""Builds the input gate from the gateway's ``inputs`` section (:class:`InputsConfig`):
``dbc/roadest.dbc`` by default, or another vehicle's signal map (one-wheel or vehicle)."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

from roadest_can.gateway.config import InputsConfig
from roadest_can.protocol.gate import InputGate
from roadest_can.protocol.gate_builder import GateConfig, roadest_gate, signal_map_gate
from roadest_can.protocol.kinds import InputKind
from roadest_can.protocol.signal_map import (
    SignalMap,
    VehicleSignalMap,
    load_any_signal_map,
    load_signal_map,
)
from roadest_can.protocol.vehicle_gate import VehicleGate


def build_gate(config: InputsConfig, source: str) -> InputGate:
    """The gate of the ``inputs`` section of the gateway config at ``source``."""
    path = _map_path(config, source)
    if path is None:
        gate_config = GateConfig(
            config.freshness, config.counter, config.data_ids, config.log_interval_s
        )
        return roadest_gate(gate_config)
    return signal_map_gate(load_signal_map(path), config.freshness, config.log_interval_s)


def _map_path(config: InputsConfig, source: str) -> Path | None:
    """The signal map's path, relative ones from the directory of the config at ``source``."""
    if config.signal_map is None:
        return None
    path = Path(config.signal_map)
    if not path.is_absolute() and source and not source.startswith("<"):
        path = Path(source).parent / path
    return path


def resolve_signal_map(config: InputsConfig, source: str) -> SignalMap | VehicleSignalMap | None:
    """The signal map the ``inputs`` section names (one-wheel or vehicle), or None."""
    path = _map_path(config, source)
    return None if path is None else load_any_signal_map(path)


def build_vehicle_gate(
    config: InputsConfig,
    source: str,
    signal_map: VehicleSignalMap,
    radius_m: Callable[[InputKind], float],
) -> VehicleGate:
    """The gate of a vehicle map with the ``inputs`` section's freshness and log settings
    (``source``, the config's path, is where the map was named)."""
    return VehicleGate(signal_map, radius_m, config.freshness, config.log_interval_s)
