"""The frame rules every input message passes, written once for both gates.

:class:`MessageRules` is what the per-frame path needs about one input message (id, format,
length, the used signals' unpacker, E2E CRC or checksum, rolling counter, freshness), looked up
once; :class:`FrameGate` applies them and keeps the counts: ``accepted``, ``ignored`` and
``rejections`` by :class:`~roadest_can.protocol.gate.RejectReason`, logged rate-limited. The
one-wheel :class:`~roadest_can.protocol.gate.InputGate` and the vehicle map's
:class:`~roadest_can.protocol.vehicle_gate.VehicleGate` are the two subclasses: they look the
frame's id up and turn the values of a frame that passed into their samples.

The checks run cheapest first: remote, CAN FD, DLC, E2E CRC, decode, checksum, timestamp,
counter. A frame that fails one changes no state; the exceptions are the counter's resync after a
jump and a receive time more than a timeout before the last accepted frame, which restarts that
message (the clock stepped back).
"""

from __future__ import annotations

import logging
import math
from collections.abc import Callable, Iterable
from typing import Any

from cantools.database.can.message import Message

from roadest_can.frame import Frame
from roadest_can.protocol.checksum import ChecksumFn
from roadest_can.protocol.counter import CounterSupervisor, CounterVerdict
from roadest_can.protocol.e2e import profile2_crc_for
from roadest_can.protocol.freshness import Freshness
from roadest_can.protocol.layout import compile_values
from roadest_can.protocol.ratelimit import RateLimitedLog
from roadest_can.protocol.reject import RejectReason

_COUNTER_REJECT = {
    CounterVerdict.REPEATED: RejectReason.COUNTER_REPEATED,
    CounterVerdict.WRONG_SEQUENCE: RejectReason.COUNTER_JUMP,
    CounterVerdict.SYNC: RejectReason.COUNTER_SYNC,
}
_ACCEPTED_COUNTER = frozenset(
    {CounterVerdict.INITIAL, CounterVerdict.OK, CounterVerdict.OK_SOME_LOST}
)
_isfinite = math.isfinite


class MessageRules:
    """The frame rules of one input message.

    ``values(payload)`` gives the ``used`` signals as one tuple, then the counter (at
    ``counter_index``) and the checksum (at ``checksum_index``) when configured and not used
    already (index -1: none); a signal the payload does not carry is ``None``. ``crc`` is the
    E2E profile 2 CRC of byte 0 (``crc_data_id``), checked before decoding.
    """

    def __init__(
        self,
        message: Message,
        used: list[str],
        freshness: Freshness,
        counter_signal: str | None = None,
        counter: CounterSupervisor | None = None,
        checksum: ChecksumFn | None = None,
        checksum_signal: str | None = None,
        crc_data_id: int | None = None,
    ) -> None:
        self.name = message.name
        self.frame_id = message.frame_id
        self.is_extended = message.is_extended_frame
        self.is_fd = message.is_fd
        self.length = message.length
        used = list(used)
        self.counter_index = _slot(used, counter_signal)
        self.checksum_index = _slot(used, checksum_signal)
        #: the used signals only, by the layout cantools defines (protocol.layout), else cantools
        self.values: Callable[[bytes | bytearray], tuple[Any, ...]] = compile_values(
            message, used
        ) or _cantools_values(message, tuple(used))
        self.crc = None if crc_data_id is None else profile2_crc_for(crc_data_id)
        self.checksum = checksum
        self.checksum_signal = checksum_signal
        self.counter_signal = counter_signal
        self.counter = counter
        self.freshness = freshness

    def restart(self) -> None:
        """Start afresh, as never seen; the counter resynchronises."""
        self.freshness.restart()
        if self.counter is not None:
            self.counter.reset()


def _slot(used: list[str], name: str | None) -> int:
    """The index of signal ``name`` in ``used`` (appended when new); -1 for none."""
    if name is None:
        return -1
    if name not in used:
        used.append(name)
    return used.index(name)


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


class FrameGate:
    """The counts and the shared per-frame checks of a gate over ``messages``."""

    def __init__(
        self,
        messages: Iterable[MessageRules],
        source: str,
        log: logging.Logger,
        log_interval_s: float,
    ) -> None:
        self._messages = tuple(messages)
        self.source = source
        self.accepted = 0  #: frames passed on
        self.ignored = 0  #: frames of ids that are not inputs
        self.rejections: dict[RejectReason, int] = dict.fromkeys(RejectReason, 0)
        self._log = RateLimitedLog(log, log_interval_s)

    # ----------------------------------------------------------------- queries
    def can_filters(self) -> list[dict[str, int | bool]]:
        """python-can ``can_filters`` passing exactly the input ids (kernel filter on SocketCAN)."""
        return [
            {
                "can_id": rules.frame_id,
                "can_mask": 0x1FFFFFFF if rules.is_extended else 0x7FF,
                "extended": rules.is_extended,
            }
            for rules in self._messages
        ]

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
        input message starts afresh, as never seen, and its counter resynchronises. The learned
        periods and the counts stay."""
        for rules in self._messages:
            rules.restart()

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

    def _checked_values(self, msg: Frame, rules: MessageRules) -> tuple[Any, ...] | None:
        """The decoded values of a frame of ``rules``' message that passes its frame rules
        (then :meth:`_accept` it once its signals passed too), else ``None`` (rejected, counted)."""
        if msg.is_remote_frame:
            self._reject(RejectReason.REMOTE_FRAME, msg, rules.name)
            return None
        if msg.is_fd is not rules.is_fd:
            self._reject(RejectReason.FD_MISMATCH, msg, rules.name)
            return None
        data = msg.data
        if len(data) != rules.length or msg.dlc != rules.length:
            detail = f"{len(data)} bytes, DLC {msg.dlc}, want {rules.length}"
            self._reject(RejectReason.WRONG_DLC, msg, detail)
            return None
        crc = rules.crc
        if crc is not None and data[0] != crc(data):
            self._reject(RejectReason.CRC_MISMATCH, msg, rules.name)
            return None
        try:
            values = rules.values(data)
        except Exception as exc:  # cantools raises several types for undecodable payloads
            self._reject(RejectReason.DECODE_ERROR, msg, exc)
            return None
        if rules.checksum is not None:
            expected = rules.checksum(msg.arbitration_id, bytes(data))
            if values[rules.checksum_index] != expected:
                self._reject(RejectReason.CRC_MISMATCH, msg, rules.name)
                return None
        t_s = msg.timestamp
        freshness = rules.freshness
        last_t_s = freshness.last_t_s
        if not _isfinite(t_s):
            self._reject(RejectReason.TIMESTAMP, msg, f"t={t_s}")
            return None
        if last_t_s is not None and t_s < last_t_s:
            if last_t_s - t_s > freshness._timeout_s:
                # the receive clock stepped back (an NTP step, a replay restarting): start this
                # input afresh rather than block it until the clock catches up
                rules.restart()
            self._reject(RejectReason.TIMESTAMP, msg, f"t={t_s} before {last_t_s}")
            return None
        counter = rules.counter
        if counter is not None:
            if last_t_s is not None and t_s - last_t_s > freshness._timeout_s:
                counter.reset()  # after a timeout the sender may have restarted
            count = values[rules.counter_index]
            if count is None:
                self._reject(RejectReason.MISSING_SIGNAL, msg, rules.counter_signal)
                return None
            if count != counter.next_ok:  # the in-sequence frame needs no classification
                verdict = counter.check(count)
                if verdict not in _ACCEPTED_COUNTER:
                    self._reject(_COUNTER_REJECT[verdict], msg, f"counter {count}")
                    return None
        return values

    def _accept(self, rules: MessageRules, values: tuple[Any, ...], t_s: float) -> None:
        """A frame passed: its counter and time become the message's baseline."""
        counter = rules.counter
        if counter is not None:
            counter.commit(values[rules.counter_index])
        rules.freshness.observe(t_s)
        self.accepted += 1
