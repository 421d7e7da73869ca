"""Sequence-counter supervision with hysteresis, after the AUTOSAR E2E Profile 2 receiver.

For each new counter value the delta to the last accepted one (modulo the counter range) says:

* 0: the frame is a repetition (``REPEATED``): rejected;
* 1: ``OK``;
* 2 .. ``max_delta``: ``OK_SOME_LOST``: frames were lost but the sequence holds, accepted;
* larger: ``WRONG_SEQUENCE``: rejected, and the supervisor resynchronises on the new value; it then
  needs ``sync_frames`` consecutive in-sequence frames (each reported ``SYNC`` and rejected) before
  frames are accepted again, as the E2E state machine does after a jump.

The first frame (or the first after :meth:`CounterSupervisor.reset`, called when the input timed
out, because the sender may have restarted) is ``INITIAL`` and accepted.

:meth:`check` only classifies; :meth:`commit` records an accepted frame. Rejected repetitions change
nothing; a jump and the frames of the resync are the supervisor's own bookkeeping (the baseline must
follow the sender) and still reach neither the estimator nor the freshness state.
"""

from __future__ import annotations

import enum
from dataclasses import dataclass
from typing import Any

from roadest_can.pickling import reduce_dataclass


class CounterVerdict(enum.Enum):
    INITIAL = "initial"
    OK = "ok"
    OK_SOME_LOST = "ok_some_lost"
    REPEATED = "repeated"
    WRONG_SEQUENCE = "wrong_sequence"
    SYNC = "sync"

    @property
    def accepted(self) -> bool:
        return self in _ACCEPTED


_ACCEPTED = frozenset({CounterVerdict.INITIAL, CounterVerdict.OK, CounterVerdict.OK_SOME_LOST})


@dataclass(frozen=True)
class CounterConfig:
    #: counter range: 16 for a 4-bit counter
    modulus: int = 16
    #: largest accepted step (1 accepts no lost frame; 3 tolerates two lost frames in a row)
    max_delta: int = 3
    #: in-sequence frames needed after a jump before frames are accepted again
    sync_frames: int = 1

    def __post_init__(self) -> None:
        if self.modulus < 2:
            raise ValueError(f"modulus must be >= 2, got {self.modulus}")
        if not 1 <= self.max_delta < self.modulus:
            raise ValueError(f"max_delta must be in 1..{self.modulus - 1}, got {self.max_delta}")
        if self.sync_frames < 0:
            raise ValueError(f"sync_frames must be >= 0, got {self.sync_frames}")

    def __reduce__(self) -> tuple[Any, tuple[Any, ...]]:
        return reduce_dataclass(self)  # compiled: pickle through __init__


class CounterSupervisor:
    """The counter state of one input message.

    ``next_ok`` is the counter value that :meth:`check` would classify ``OK`` (the in-sequence
    frame), or -1 when none would (no baseline, or a resync under way): the gate compares against
    it and calls :meth:`check` only for every other value.
    """

    __slots__ = ("config", "_last", "_sync_left", "_modulus", "_max_delta", "next_ok")

    def __init__(self, config: CounterConfig | None = None) -> None:
        self.config = config or CounterConfig()
        self._modulus = self.config.modulus
        self._max_delta = self.config.max_delta
        self._last: int | None = None
        self._sync_left = 0
        self.next_ok = -1

    def _moved(self, last: int | None, sync_left: int) -> None:
        self._last = last
        self._sync_left = sync_left
        self.next_ok = -1 if last is None or sync_left else (last + 1) % self._modulus

    def reset(self) -> None:
        """Forget the sequence: the next frame is ``INITIAL``."""
        self._moved(None, 0)

    @property
    def last(self) -> int | None:
        return self._last

    def check(self, counter: int) -> CounterVerdict:
        """Classify ``counter``; a ``WRONG_SEQUENCE`` or ``SYNC`` frame moves the baseline."""
        last = self._last
        if last is None:
            return CounterVerdict.INITIAL
        delta = (counter - last) % self._modulus
        if delta == 0:
            return CounterVerdict.REPEATED
        if delta > self._max_delta:
            self._moved(counter, self.config.sync_frames)
            return CounterVerdict.WRONG_SEQUENCE
        if self._sync_left:
            self._moved(counter, self._sync_left - 1 if delta == 1 else self.config.sync_frames)
            return CounterVerdict.SYNC
        return CounterVerdict.OK if delta == 1 else CounterVerdict.OK_SOME_LOST

    def commit(self, counter: int) -> None:
        """Record the counter of a frame that passed every check (no resync is under way then)."""
        self._last = counter
        self.next_ok = (counter + 1) % self._modulus
