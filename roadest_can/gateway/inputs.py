"""The gateway's ``inputs:`` section: roadest.dbc by default, or another vehicle's signal map.

inputs:
  signal_map: null            # path to a signal-map YAML (another vehicle's DBC); relative
                              # paths are taken from the gateway config's directory
  freshness: {timeout_factor: 10, period_s: null}   # protocol.freshness.FreshnessConfig
  counter: {max_delta: 3, sync_frames: 1}           # protocol.counter.CounterConfig
  data_ids: {}                # E2E data ID per message name (default: low byte of the id)
  log_interval_s: 1.0         # rate limit of rejection log lines, per reason
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from roadest_can.pickling import reduce_dataclass
from roadest_can.protocol.counter import CounterConfig
from roadest_can.protocol.freshness import FreshnessConfig
from roadest_can.protocol.gate import GateConfig, InputGate
from roadest_can.protocol.signal_map import (
    SignalMap,
    VehicleSignalMap,
    load_any_signal_map,
    load_signal_map,
)
from roadest_can.protocol.vehicle_gate import VehicleGate
from roadest_can.typed_config import build


@dataclass(frozen=True)
class InputsConfig:
    signal_map: str | None = None
    freshness: FreshnessConfig = field(default_factory=FreshnessConfig)
    counter: CounterConfig = field(default_factory=CounterConfig)
    data_ids: dict[str, int] = field(default_factory=dict)
    log_interval_s: float = 1.0

    def __reduce__(self) -> tuple[Any, tuple[Any, ...]]:
        return reduce_dataclass(self)  # compiled: pickle through __init__


def build_gate(mapping: dict[str, Any], source: str) -> InputGate:
    """Validate the ``inputs`` mapping of the gateway config at ``source`` and build the gate."""
    config = build(InputsConfig, mapping, source, "inputs")
    if config.signal_map is None:
        gate_config = GateConfig(config.freshness, config.counter, config.data_ids,
                                 config.log_interval_s)  # fmt: skip
        return InputGate.roadest(gate_config)
    path = Path(config.signal_map)
    if not path.is_absolute() and source and not source.startswith("<"):
        path = Path(source).parent / path
    return InputGate.from_signal_map(load_signal_map(path), config.freshness, config.log_interval_s)


def _map_path(config: InputsConfig, source: str) -> Path | None:
    if config.signal_map is None:
        return None
    path = Path(config.signal_map)
    if not path.is_absolute() and source and not source.startswith("<"):
        path = Path(source).parent / path
    return path


def resolve_signal_map(mapping: dict[str, Any], source: str) -> SignalMap | VehicleSignalMap | None:
    """The signal map the ``inputs`` section names (one-wheel or vehicle), or None."""
    config = build(InputsConfig, mapping, source, "inputs")
    path = _map_path(config, source)
    return None if path is None else load_any_signal_map(path)


def build_vehicle_gate(
    mapping: dict[str, Any],
    source: str,
    signal_map: VehicleSignalMap,
    radius_m: Callable[[str], float],
) -> VehicleGate:
    """The gate of a vehicle map with the ``inputs`` section's freshness and log settings."""
    config = build(InputsConfig, mapping, source, "inputs")
    return VehicleGate(signal_map, radius_m, config.freshness, config.log_interval_s)
