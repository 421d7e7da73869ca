"""Building the input gate: which messages and signals are inputs, read from a DBC or a signal map.

The per-frame path is :class:`roadest_can.protocol.gate.InputGate`; this module runs once, at
start or reload: it looks the input messages up (``WheelSpeed``/``WheelTorque`` of
``dbc/roadest.dbc``, or the messages a :class:`SignalMap` names in another vehicle's DBC), their
signal ranges, counters and checksums, and hands the gate one :class:`GateInput` per input.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass, field

from cantools.database.can.message import Message

from roadest_can.protocol.checksum import make_checksum
from roadest_can.protocol.counter import CounterConfig, CounterSupervisor
from roadest_can.protocol.dbc import roadest_db
from roadest_can.protocol.e2e import default_data_id
from roadest_can.protocol.freshness import Freshness, FreshnessConfig
from roadest_can.protocol.gate import GateInput, InputGate
from roadest_can.protocol.kinds import InputKind
from roadest_can.protocol.signal_map import InputMap, SignalMap

#: the inputs of dbc/roadest.dbc: (kind, message, signal)
ROADEST_INPUTS = (
    (InputKind.OMEGA, "WheelSpeed", "omega"),
    (InputKind.TORQUE, "WheelTorque", "torque"),
)


@dataclass(frozen=True)
class GateConfig:
    """Gate settings for inputs read from ``dbc/roadest.dbc``."""

    freshness: FreshnessConfig = field(default_factory=FreshnessConfig)
    counter: CounterConfig = field(default_factory=CounterConfig)
    #: message name -> E2E data ID (default: low byte of the frame id)
    data_ids: dict[str, int] = field(default_factory=dict)
    #: s between two log records of the same reject reason
    log_interval_s: float = 1.0


def roadest_gate(
    config: GateConfig | None = None, dbc: str | os.PathLike[str] | None = None
) -> InputGate:
    """The gate for ``WheelSpeed`` and ``WheelTorque`` of the roadest DBC (E2E protected)."""
    config = config or GateConfig()
    db = roadest_db(dbc)
    inputs = []
    for kind, name, signal in ROADEST_INPUTS:
        message = db.get_message_by_name(name)
        inputs.append(
            GateInput(
                kind,
                message,
                signal_ranges(message, (signal,)),
                1.0,
                Freshness(config.freshness),
                "counter",
                CounterSupervisor(config.counter),
                crc_data_id=config.data_ids.get(name, default_data_id(message.frame_id)),
            )
        )
    return InputGate(inputs, str(dbc or "dbc/roadest.dbc"), config.log_interval_s)


def signal_map_gate(
    signal_map: SignalMap, freshness: FreshnessConfig | None = None, log_interval_s: float = 1.0
) -> InputGate:
    """The gate for the inputs of a validated :class:`SignalMap`."""
    freshness = freshness or FreshnessConfig()
    inputs = [_mapped_input(signal_map, spec, freshness) for spec in signal_map.inputs()]
    return InputGate(inputs, signal_map.source, log_interval_s)


def _mapped_input(signal_map: SignalMap, spec: InputMap, freshness: FreshnessConfig) -> GateInput:
    message = signal_map.database.get_message_by_name(spec.message)
    if spec.period_s is not None:
        freshness = FreshnessConfig(timeout_factor=freshness.timeout_factor, period_s=spec.period_s)
    checksum = None
    if spec.checksum is not None:
        checksum = make_checksum(
            spec.checksum.algorithm,
            message.get_signal_by_name(spec.checksum.signal),
            message.length,
            spec.checksum.data_id,
        )
    return GateInput(
        spec.kind,
        message,
        signal_ranges(message, spec.signals),
        spec.factor_to_si,
        Freshness(freshness),
        None if spec.counter is None else spec.counter.signal,
        None if spec.counter is None else CounterSupervisor(spec.counter.config),
        checksum=checksum,
        checksum_signal=None if spec.checksum is None else spec.checksum.signal,
    )


def signal_ranges(message: Message, names: tuple[str, ...]) -> tuple[tuple[str, float, float], ...]:
    """``(name, minimum, maximum)`` of each signal, from the DBC (+-inf where it gives none)."""
    out = []
    for name in names:
        signal = message.get_signal_by_name(name)
        low = -math.inf if signal.minimum is None else float(signal.minimum)
        high = math.inf if signal.maximum is None else float(signal.maximum)
        out.append((name, low, high))
    return tuple(out)
