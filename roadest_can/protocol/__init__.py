"""The bus protocol: ``dbc/roadest.dbc``, AUTOSAR E2E, the input gate and signal maps.

Pure functions of (timestamp, frame) and state: no clock, no bus. See ``docs/protocol.md``.
"""

from roadest_can.protocol.codec import Encoder, decode_frame
from roadest_can.protocol.counter import CounterConfig, CounterSupervisor, CounterVerdict
from roadest_can.protocol.dbc import load_dbc, roadest_db
from roadest_can.protocol.freshness import FreshnessConfig, InputState, InputValidity
from roadest_can.protocol.gate import InputGate, InputSample, RejectReason, Validity
from roadest_can.protocol.gate_builder import GateConfig, roadest_gate, signal_map_gate
from roadest_can.protocol.kinds import InputKind
from roadest_can.protocol.signal_map import SignalMap, load_signal_map, signal_map_from_mapping
from roadest_can.protocol.status import Status, worst

__all__ = [
    "CounterConfig",
    "CounterSupervisor",
    "CounterVerdict",
    "Encoder",
    "FreshnessConfig",
    "GateConfig",
    "InputGate",
    "InputKind",
    "InputSample",
    "InputState",
    "InputValidity",
    "RejectReason",
    "SignalMap",
    "Status",
    "Validity",
    "decode_frame",
    "load_dbc",
    "load_signal_map",
    "roadest_db",
    "roadest_gate",
    "signal_map_gate",
    "signal_map_from_mapping",
    "worst",
]
