"""The input gate of a vehicle map: one frame may carry several inputs (four wheel speeds).

:class:`VehicleGate` applies the one-wheel gate's frame rules per message (error frame, id,
remote, CAN FD, DLC, checksum, decode, timestamp, counter: a frame that fails one changes nothing
and is counted in ``rejections`` by :class:`~roadest_can.protocol.gate.RejectReason`) and then
checks each signal on its own: a wheel speed with its fault bit set, out of its range or not
finite is dropped and counted (``WHEEL_FAULT``, ``OUT_OF_RANGE``, ``NOT_FINITE``) while the other
signals of the frame are still used. The result is a :class:`VehicleSample` in SI units.
Freshness is per message: :meth:`VehicleGate.fresh` of an input kind is its message's.
"""

from __future__ import annotations

import logging
import math
from collections.abc import Callable

import can
from cantools.database.can.message import Message

from roadest_can.errors import ConfigError
from roadest_can.frame import Frame
from roadest_can.protocol.checksum import ChecksumFn, make_checksum
from roadest_can.protocol.counter import CounterSupervisor
from roadest_can.protocol.frame_rules import FrameGate, MessageRules
from roadest_can.protocol.freshness import Freshness, FreshnessConfig, InputValidity
from roadest_can.protocol.kinds import WHEEL_KINDS, InputKind
from roadest_can.protocol.reject import RejectReason
from roadest_can.protocol.signal_map import VehicleInput, VehicleSignalMap

log = logging.getLogger(__name__)


class VehicleSample:
    """The inputs of one accepted frame at ``t_s`` (s): ``values`` by kind, in SI units
    (wheel speeds m/s at the wheel's circumference, acceleration m/s^2, force N, brake pressed
    0/1, brake pressure in the map's unit x gain, vehicle speed m/s)."""

    __slots__ = ("t_s", "message", "values", "dropped")

    def __init__(
        self,
        t_s: float,
        message: str,
        values: dict[InputKind, float],
        dropped: tuple[InputKind, ...],
    ) -> None:
        self.t_s = t_s
        self.message = message
        self.values = values
        #: kinds of this frame that were dropped (fault bit, range, not finite)
        self.dropped = dropped

    def __repr__(self) -> str:
        return f"VehicleSample(t_s={self.t_s!r}, values={self.values!r}, dropped={self.dropped!r})"


class _Signal:
    __slots__ = ("kind", "index", "factor", "low", "high", "fault_index", "gear_index", "gears")

    def __init__(
        self, spec: VehicleInput, index: int, factor: float, fault_index: int, gear_index: int
    ) -> None:
        self.kind = spec.kind
        self.index = index
        self.factor = factor
        self.low = spec.low
        self.high = spec.high
        self.fault_index = fault_index
        self.gear_index = gear_index
        self.gears = dict(spec.gear_ratios)


class _MessageInput(MessageRules):
    """One message of the map: its frame rules and the signals it carries."""

    def __init__(
        self,
        message: Message,
        specs: tuple[VehicleInput, ...],
        freshness: FreshnessConfig,
        radius_m: Callable[[InputKind], float],
    ) -> None:
        first = specs[0]
        used: list[str] = []

        def slot(name: str | None) -> int:
            if name is None:
                return -1
            if name not in used:
                used.append(name)
            return used.index(name)

        self.signals: list[_Signal] = []
        for spec in specs:
            factor = spec.factor_to_si
            if spec.angular:
                factor *= radius_m(spec.kind)
            if spec.gear_ratio is not None:
                factor *= spec.gear_ratio
            self.signals.append(
                _Signal(
                    spec, slot(spec.signal), factor, slot(spec.fault_signal), slot(spec.gear_signal)
                )
            )
        checksum: ChecksumFn | None = None
        if first.checksum is not None:
            checksum = make_checksum(
                first.checksum.algorithm,
                message.get_signal_by_name(first.checksum.signal),
                message.length,
                first.checksum.data_id,
            )
        if first.period_s is not None:
            freshness = FreshnessConfig(
                timeout_factor=freshness.timeout_factor, period_s=first.period_s
            )
        super().__init__(
            message,
            used,
            Freshness(freshness),
            first.counter.signal if first.counter else None,
            CounterSupervisor(first.counter.config) if first.counter else None,
            checksum,
            first.checksum.signal if first.checksum else None,
        )


class VehicleGate(FrameGate):
    """Classifies frames into :class:`VehicleSample` s; the frame rules and counts of
    :class:`~roadest_can.protocol.frame_rules.FrameGate`, as ``InputGate``."""

    def __init__(
        self,
        signal_map: VehicleSignalMap,
        radius_m: Callable[[InputKind], float],
        freshness: FreshnessConfig | None = None,
        log_interval_s: float = 1.0,
    ) -> None:
        freshness = freshness or FreshnessConfig()
        self.source = signal_map.source
        self.signal_map = signal_map
        self._inputs: dict[int, _MessageInput] = {}
        self._by_kind: dict[InputKind, _MessageInput] = {}
        for name, specs in signal_map.by_message().items():
            message = signal_map.database.get_message_by_name(name)
            inp = _MessageInput(message, specs, freshness, radius_m)
            if inp.frame_id in self._inputs:  # pragma: no cover - names are unique in a DBC
                raise ConfigError(self.source, name, f"frame id {inp.frame_id:#x} used twice")
            self._inputs[inp.frame_id] = inp
            for spec in specs:
                self._by_kind[spec.kind] = inp
        self._wheel_kinds = tuple(k for k in WHEEL_KINDS if k in self._by_kind)
        super().__init__(self._inputs.values(), self.source, log, log_interval_s)

    # ----------------------------------------------------------------- queries
    @property
    def kinds(self) -> tuple[InputKind, ...]:
        return tuple(self._by_kind)

    @property
    def wheel_kinds(self) -> tuple[InputKind, ...]:
        return self._wheel_kinds

    def has(self, kind: InputKind) -> bool:
        return kind in self._by_kind

    def fresh(self, kind: InputKind, t_s: float) -> bool:
        inp = self._by_kind.get(kind)
        return inp is not None and inp.freshness.is_fresh(t_s)

    def validity(self, kind: InputKind, t_s: float) -> InputValidity | None:
        inp = self._by_kind.get(kind)
        return None if inp is None else inp.freshness.validity(t_s)

    def count(self, reason: RejectReason, t_s: float, detail: object = "") -> None:
        """Count a rejection found after the gate (the estimator's plausibility checks)."""
        self.rejections[reason] += 1
        self._log.warning(
            reason, t_s, "rejected input at t=%.9g s: %s %s", t_s, reason.value, detail
        )

    # ----------------------------------------------------------------- hot path
    def process(self, msg: can.Message | Frame) -> VehicleSample | None:
        """Gate one received frame; ``msg.timestamp`` (s) is its time."""
        frame = msg if isinstance(msg, Frame) else Frame.from_message(msg)
        if frame.is_error_frame:
            self._reject(RejectReason.ERROR_FRAME, frame)
            return None
        inp = self._inputs.get(frame.arbitration_id)
        if inp is None or frame.is_extended_id is not inp.is_extended:
            self.ignored += 1
            return None
        return self._process(frame, inp)

    def _process(self, msg: Frame, inp: _MessageInput) -> VehicleSample | None:
        values = self._checked_values(msg, inp)
        if values is None:
            return None
        out: dict[InputKind, float] = {}
        dropped: list[InputKind] = []
        for sig in inp.signals:
            value = values[sig.index]
            if value is None:
                self._reject(RejectReason.MISSING_SIGNAL, msg, sig.kind)
                dropped.append(sig.kind)
                continue
            if sig.fault_index >= 0 and values[sig.fault_index]:
                self._reject(RejectReason.WHEEL_FAULT, msg, sig.kind)
                dropped.append(sig.kind)
                continue
            if not _isfinite(value):
                self._reject(RejectReason.NOT_FINITE, msg, f"{sig.kind}={value}")
                dropped.append(sig.kind)
                continue
            if not sig.low <= value <= sig.high:
                self._reject(RejectReason.OUT_OF_RANGE, msg, f"{sig.kind}={value}")
                dropped.append(sig.kind)
                continue
            factor = sig.factor
            if sig.gear_index >= 0:
                ratio = sig.gears.get(int(values[sig.gear_index] or 0))
                if ratio is None:  # neutral, park or an unknown gear: no drive through it
                    ratio = 0.0
                factor *= ratio
            out[sig.kind] = factor * value
        t_s = msg.timestamp
        self._accept(inp, values, t_s)
        return VehicleSample(t_s, inp.name, out, tuple(dropped))


_isfinite = math.isfinite
