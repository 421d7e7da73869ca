"""The input gate: every received frame is classified before anything reaches the estimator.

``InputGate.process(msg)`` returns an :class:`InputSample` in SI units, or ``None`` when the frame
is not an input (counted in ``ignored``) or is rejected (counted in ``rejections`` by
:class:`RejectReason`, logged rate-limited). A rejected frame changes no freshness or sample
state; the exceptions are the counter's resync after a jump and a receive time more than a timeout
before the last accepted frame, which restarts that input (the clock stepped back).
The checks run cheapest first: error frame, id lookup, remote, CAN FD, DLC, checksum, decode,
timestamp, counter, finiteness and range of the used signals.
"""

from __future__ import annotations

import enum
import logging
import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import can
from cantools.database.can.message import Message

from roadest_can.errors import ConfigError
from roadest_can.frame import Frame
from roadest_can.pickling import reduce_dataclass
from roadest_can.protocol.checksum import ChecksumFn
from roadest_can.protocol.counter import CounterSupervisor, CounterVerdict
from roadest_can.protocol.e2e import profile2_crc_for
from roadest_can.protocol.freshness import (
    Freshness,
    InputState,
    InputValidity,
    absent,
)
from roadest_can.protocol.kinds import InputKind
from roadest_can.protocol.layout import compile_values
from roadest_can.protocol.ratelimit import RateLimitedLog
from roadest_can.protocol.status import Status

log = logging.getLogger(__name__)


class RejectReason(enum.Enum):
    """Why a frame on an input id did not reach the estimator."""

    ERROR_FRAME = "error_frame"
    REMOTE_FRAME = "remote_frame"
    FD_MISMATCH = "fd_mismatch"
    WRONG_DLC = "wrong_dlc"
    CRC_MISMATCH = "crc_mismatch"
    DECODE_ERROR = "decode_error"
    MISSING_SIGNAL = "missing_signal"
    COUNTER_REPEATED = "counter_repeated"
    COUNTER_JUMP = "counter_jump"
    COUNTER_SYNC = "counter_sync"
    NOT_FINITE = "not_finite"
    OUT_OF_RANGE = "out_of_range"
    TIMESTAMP = "timestamp"
    #: vehicle inputs (protocol.vehicle_gate, vehicle.estimator): a wheel's own fault bit set
    WHEEL_FAULT = "wheel_fault"
    #: a wheel speed whose innovation fails the chi-square gate of the vehicle estimator
    INNOVATION = "innovation"
    #: a value inside its range but physically implausible (acceleration against the wheels)
    IMPLAUSIBLE = "implausible"
    #: a signal that contradicts the others for too long (brake pressed while accelerating)
    STUCK = "stuck"

    @property
    def group(self) -> str:
        """The ``EstimatorStatus`` counter it is reported in: ``format``, ``e2e`` or ``value``."""
        return _GROUPS[self]


_GROUPS = {
    RejectReason.ERROR_FRAME: "format",
    RejectReason.REMOTE_FRAME: "format",
    RejectReason.FD_MISMATCH: "format",
    RejectReason.WRONG_DLC: "format",
    RejectReason.DECODE_ERROR: "format",
    RejectReason.MISSING_SIGNAL: "format",
    RejectReason.TIMESTAMP: "format",
    RejectReason.CRC_MISMATCH: "e2e",
    RejectReason.COUNTER_REPEATED: "e2e",
    RejectReason.COUNTER_JUMP: "e2e",
    RejectReason.COUNTER_SYNC: "e2e",
    RejectReason.NOT_FINITE: "value",
    RejectReason.OUT_OF_RANGE: "value",
    RejectReason.WHEEL_FAULT: "value",
    RejectReason.INNOVATION: "value",
    RejectReason.IMPLAUSIBLE: "value",
    RejectReason.STUCK: "value",
}
_COUNTER_REJECT = {
    CounterVerdict.REPEATED: RejectReason.COUNTER_REPEATED,
    CounterVerdict.WRONG_SEQUENCE: RejectReason.COUNTER_JUMP,
    CounterVerdict.SYNC: RejectReason.COUNTER_SYNC,
}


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


class GateInput:
    """Everything the hot path needs about one input message, looked up once.

    ``values(payload)`` gives the used signals as one tuple: the ``fields`` first, then the
    counter (at ``counter_index``) and the checksum (at ``checksum_index``) when configured; a
    signal the payload does not carry is ``None``.
    """

    __slots__ = (
        "kind",
        "name",
        "frame_id",
        "is_extended",
        "is_fd",
        "length",
        "values",
        "crc",
        "checksum",
        "checksum_signal",
        "checksum_index",
        "counter_signal",
        "counter_index",
        "counter",
        "fields",
        "factor",
        "freshness",
    )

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
        self.kind = kind
        self.name = message.name
        self.frame_id = message.frame_id
        self.is_extended = message.is_extended_frame
        self.is_fd = message.is_fd
        self.length = message.length
        # the used signals only, by the layout cantools defines (protocol.layout), else cantools
        used = [name for name, _, _ in fields]
        self.counter_index = self.checksum_index = -1
        if counter_signal is not None:
            self.counter_index = len(used)
            used.append(counter_signal)
        if checksum_signal is not None:
            self.checksum_index = len(used)
            used.append(checksum_signal)
        self.values: Callable[[bytes | bytearray], tuple[Any, ...]] = compile_values(
            message, used
        ) or _cantools_values(message, tuple(used))
        self.crc = None if crc_data_id is None else profile2_crc_for(crc_data_id)
        self.checksum = checksum
        self.checksum_signal = checksum_signal
        self.counter_signal = counter_signal
        self.counter = counter
        #: (name, low, high, bounded): bounded when both limits are finite (the range check alone
        #: then rejects infinities and NaN; which of the two reasons is sorted out on rejection)
        self.fields = tuple(
            (name, low, high, math.isfinite(low) and math.isfinite(high))
            for name, low, high in fields
        )
        self.factor = factor
        self.freshness = freshness


def _cantools_values(
    message: Message, names: tuple[str, ...]
) -> Callable[[bytes | bytearray], tuple[Any, ...]]:
    """``compile_values`` through cantools ``Message.decode`` (a layout not compiled)."""
    decode = message.decode

    def values(payload: bytes | bytearray) -> tuple[Any, ...]:
        decoded = decode(bytes(payload), decode_choices=False)
        assert isinstance(decoded, dict)
        return tuple(decoded.get(name) for name in names)

    return values


class InputGate:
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
        self.source = source
        self.accepted = 0
        self.ignored = 0
        self.rejections: dict[RejectReason, int] = dict.fromkeys(RejectReason, 0)
        self._log = RateLimitedLog(log, log_interval_s)

    # ----------------------------------------------------------------- queries
    @property
    def kinds(self) -> tuple[InputKind, ...]:
        return tuple(self._by_kind)

    def can_filters(self) -> list[dict[str, int | bool]]:
        """python-can ``can_filters`` passing exactly the input ids (kernel filter on SocketCAN)."""
        return [
            {
                "can_id": inp.frame_id,
                "can_mask": 0x1FFFFFFF if inp.is_extended else 0x7FF,
                "extended": inp.is_extended,
            }
            for inp in self._inputs.values()
        ]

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

    def rejections_by_group(self) -> dict[str, int]:
        """Rejections summed as ``EstimatorStatus`` counts: ``format``, ``e2e`` and ``value``."""
        groups = {"format": 0, "e2e": 0, "value": 0}
        for reason, count in self.rejections.items():
            groups[reason.group] += count
        return groups

    @property
    def rejected(self) -> int:
        return sum(self.rejections.values())

    def restart(self) -> None:
        """The time line of the traffic broke (replay: a long gap, or time going back): every
        input starts afresh, as never seen, and its counter resynchronises. The learned periods
        and the counts stay."""
        for inp in self._inputs.values():
            inp.freshness.restart()
            if inp.counter is not None:
                inp.counter.reset()

    # ----------------------------------------------------------------- hot path
    def _reject(self, reason: RejectReason, msg: Frame, detail: object = "") -> None:
        """Count and log (rate-limited) a rejection; callers return ``None`` after it."""
        self.rejections[reason] += 1
        self._log.warning(
            reason,
            msg.timestamp,
            "rejected frame id %#x at t=%.9g s: %s %s",
            msg.arbitration_id,
            msg.timestamp,
            reason.value,
            detail,
        )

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
        if msg.is_remote_frame:
            self._reject(RejectReason.REMOTE_FRAME, msg, inp.name)
            return None
        if msg.is_fd is not inp.is_fd:
            self._reject(RejectReason.FD_MISMATCH, msg, inp.name)
            return None
        data = msg.data
        if len(data) != inp.length or msg.dlc != inp.length:
            detail = f"{len(data)} bytes, DLC {msg.dlc}, want {inp.length}"
            self._reject(RejectReason.WRONG_DLC, msg, detail)
            return None
        crc = inp.crc
        if crc is not None and data[0] != crc(data):
            self._reject(RejectReason.CRC_MISMATCH, msg, inp.name)
            return None
        try:
            values = inp.values(data)
        except Exception as exc:  # cantools raises several types for undecodable payloads
            self._reject(RejectReason.DECODE_ERROR, msg, exc)
            return None
        if inp.checksum is not None:
            expected = inp.checksum(msg.arbitration_id, bytes(data))
            if values[inp.checksum_index] != expected:
                self._reject(RejectReason.CRC_MISMATCH, msg, inp.name)
                return None
        t_s = msg.timestamp
        freshness = inp.freshness
        last_t_s = freshness.last_t_s
        if not _isfinite(t_s):
            self._reject(RejectReason.TIMESTAMP, msg, f"t={t_s}")
            return None
        if last_t_s is not None and t_s < last_t_s:
            if last_t_s - t_s > freshness._timeout_s:
                # the receive clock stepped back (an NTP step, a replay restarting): start this
                # input afresh rather than block it until the clock catches up
                freshness.restart()
                if inp.counter is not None:
                    inp.counter.reset()
            self._reject(RejectReason.TIMESTAMP, msg, f"t={t_s} before {last_t_s}")
            return None
        counter = inp.counter
        count: Any = 0
        if counter is not None:
            if last_t_s is not None and t_s - last_t_s > freshness._timeout_s:
                counter.reset()  # after a timeout the sender may have restarted
            count = values[inp.counter_index]
            if count is None:
                self._reject(RejectReason.MISSING_SIGNAL, msg, inp.counter_signal)
                return None
            if count != counter.next_ok:  # the in-sequence frame needs no classification
                verdict = counter.check(count)
                if verdict not in _ACCEPTED_COUNTER:
                    self._reject(_COUNTER_REJECT[verdict], msg, f"counter {count}")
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
        if counter is not None:
            counter.commit(count)
        freshness.observe(t_s)
        self.accepted += 1
        return InputSample(inp.kind, t_s, si)


_isfinite = math.isfinite
_ACCEPTED_COUNTER = frozenset(
    {CounterVerdict.INITIAL, CounterVerdict.OK, CounterVerdict.OK_SOME_LOST}
)
