"""The input gate: every received frame is classified before anything reaches the estimator.

``InputGate.process(msg)`` returns an :class:`InputSample` in SI units, or ``None`` when the frame
is not an input (counted in ``ignored``) or is rejected (counted in ``rejections`` by
:class:`RejectReason`, logged rate-limited). The frame rules (remote, CAN FD, DLC, checksum,
decode, timestamp, counter) are :class:`~roadest_can.protocol.frame_rules.FrameGate`'s, shared
with the vehicle gate; this module adds the finiteness and range of the used signals and their
mean in SI units. A rejected frame changes no freshness or sample state (the exceptions are in
:mod:`~roadest_can.protocol.frame_rules`).
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass
from typing import Any

import can
from cantools.database.can.message import Message

from roadest_can.errors import ConfigError
from roadest_can.frame import Frame
from roadest_can.pickling import reduce_dataclass
from roadest_can.protocol.checksum import ChecksumFn
from roadest_can.protocol.counter import CounterSupervisor
from roadest_can.protocol.frame_rules import FrameGate, MessageRules
from roadest_can.protocol.freshness import (
    Freshness,
    InputState,
    InputValidity,
    absent,
)
from roadest_can.protocol.kinds import InputKind
from roadest_can.protocol.reject import RejectReason
from roadest_can.protocol.status import Status

log = logging.getLogger(__name__)

__all__ = ["GateInput", "InputGate", "InputSample", "RejectReason", "Validity"]


class InputSample:
    """One accepted input: ``kind`` :attr:`InputKind.OMEGA` (rad/s) or :attr:`InputKind.TORQUE`
    (N m) at ``t_s`` (s).

    A plain class (compiled, one C allocation; a named tuple's ``__new__`` runs interpreted)."""

    __slots__ = ("kind", "t_s", "value")

    def __init__(self, kind: InputKind, t_s: float, value: float) -> None:
        self.kind = kind
        self.t_s = t_s
        self.value = value

    def __repr__(self) -> str:
        return f"InputSample(kind={self.kind!r}, t_s={self.t_s!r}, value={self.value!r})"


@dataclass(frozen=True)
class Validity:
    """Freshness of both inputs at one time."""

    omega: InputValidity
    torque: InputValidity

    @property
    def status(self) -> Status:
        """OK when both are fresh; SENSOR_TIMEOUT if one is stale or never seen; DEGRADED
        when torque is not configured at all (the estimator runs without the input)."""
        states = (self.omega.state, self.torque.state)
        if any(s in (InputState.STALE, InputState.NEVER_SEEN) for s in states):
            return Status.SENSOR_TIMEOUT
        if self.omega.state is InputState.ABSENT:  # pragma: no cover - omega is always configured
            return Status.FAULT
        if self.torque.state is InputState.ABSENT:
            return Status.DEGRADED
        return Status.OK

    def __reduce__(self) -> tuple[Any, tuple[Any, ...]]:
        return reduce_dataclass(self)  # compiled: pickle through __init__


class GateInput(MessageRules):
    """One input message of the gate: its :class:`MessageRules` and the used signals.

    ``values(payload)`` gives the ``fields`` first, then the counter and the checksum.
    """

    def __init__(
        self,
        kind: InputKind,
        message: Message,
        fields: tuple[tuple[str, float, float], ...],
        factor: float,
        freshness: Freshness,
        counter_signal: str | None,
        counter: CounterSupervisor | None,
        crc_data_id: int | None = None,
        checksum: ChecksumFn | None = None,
        checksum_signal: str | None = None,
    ) -> None:
        super().__init__(
            message,
            [name for name, _, _ in fields],
            freshness,
            counter_signal,
            counter,
            checksum,
            checksum_signal,
            crc_data_id,
        )
        self.kind = kind
        #: (name, low, high, bounded): bounded when both limits are finite (the range check alone
        #: then rejects infinities and NaN; which of the two reasons is sorted out on rejection)
        self.fields = tuple(
            (name, low, high, math.isfinite(low) and math.isfinite(high))
            for name, low, high in fields
        )
        self.factor = factor


class InputGate(FrameGate):
    """Classifies received frames into estimator inputs and rejections.

    Built by :mod:`roadest_can.protocol.gate_builder` (``roadest_gate``: ``WheelSpeed`` and
    ``WheelTorque`` of ``dbc/roadest.dbc``; ``signal_map_gate``: another vehicle's DBC).
    Attributes: ``accepted`` (frames passed on), ``ignored`` (ids that are not inputs),
    ``rejections`` (count per :class:`RejectReason`).
    """

    def __init__(self, inputs: list[GateInput], source: str, log_interval_s: float = 1.0) -> None:
        self._inputs: dict[int, GateInput] = {}
        self._by_kind: dict[InputKind, GateInput] = {}
        for inp in inputs:
            if inp.frame_id in self._inputs:
                raise ConfigError(
                    source, inp.kind.map_key, f"frame id {inp.frame_id:#x} used twice"
                )
            if inp.kind in self._by_kind:
                raise ConfigError(source, inp.kind.map_key, "configured twice")
            self._inputs[inp.frame_id] = inp
            self._by_kind[inp.kind] = inp
        if InputKind.OMEGA not in self._by_kind:
            raise ConfigError(source, InputKind.OMEGA.value, "no wheel-speed input configured")
        super().__init__(inputs, source, log, log_interval_s)

    # ----------------------------------------------------------------- queries
    @property
    def kinds(self) -> tuple[InputKind, ...]:
        return tuple(self._by_kind)

    def validity(self, t_s: float) -> Validity:
        """Fresh / stale / never seen / absent for each input at time ``t_s`` (s)."""
        return Validity(self._validity(InputKind.OMEGA, t_s), self._validity(InputKind.TORQUE, t_s))

    def _validity(self, kind: InputKind, t_s: float) -> InputValidity:
        inp = self._by_kind.get(kind)
        return absent() if inp is None else inp.freshness.validity(t_s)

    def fresh(self, kind: InputKind, t_s: float) -> bool:
        """``validity(t_s)`` of input ``kind`` is fresh (the cheap form for the hot path)."""
        inp = self._by_kind.get(kind)
        return inp is not None and inp.freshness.is_fresh(t_s)

    def timeout_s(self, kind: InputKind) -> float:
        """s; how long input ``kind`` may be silent and still count as fresh (inf: absent)."""
        inp = self._by_kind.get(kind)
        return math.inf if inp is None else inp.freshness.timeout_s

    # ----------------------------------------------------------------- hot path
    def process(self, msg: can.Message | Frame) -> InputSample | None:
        """Gate one received frame; ``msg.timestamp`` (s) is its time."""
        return self._process(msg if isinstance(msg, Frame) else Frame.from_message(msg))

    def _process(self, msg: Frame) -> InputSample | None:
        if msg.is_error_frame:
            self._reject(RejectReason.ERROR_FRAME, msg)
            return None
        inp = self._inputs.get(msg.arbitration_id)
        if inp is None or msg.is_extended_id is not inp.is_extended:
            self.ignored += 1
            return None
        values = self._checked_values(msg, inp)
        if values is None:
            return None
        fields = inp.fields
        total = 0.0
        index = 0  # a zip over values and fields costs more than the whole check
        for name, low, high, bounded in fields:
            value = values[index]
            index += 1
            if value is None:
                self._reject(RejectReason.MISSING_SIGNAL, msg, name)
                return None
            if not (low <= value <= high and (bounded or _isfinite(value))):
                reason = RejectReason.OUT_OF_RANGE if _isfinite(value) else RejectReason.NOT_FINITE
                self._reject(reason, msg, f"{name}={value}")
                return None
            total += value
        si = inp.factor * total / len(fields)
        if not _isfinite(si):  # pragma: no cover - finite inputs and a finite factor
            self._reject(RejectReason.NOT_FINITE, msg, f"{inp.kind}={si}")
            return None
        t_s = msg.timestamp
        self._accept(inp, values, t_s)
        return InputSample(inp.kind, t_s, si)


_isfinite = math.isfinite
