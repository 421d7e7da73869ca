"""Freshness of an input: its period (configured or learned) and a timeout of 10x that period.

Real vehicles send wheel speeds at 50-100 Hz, the virtual ECU at 1 kHz. Unless a period is
configured, it is learned as the median of the last ``window`` inter-arrival times of accepted
frames (robust to lost frames, bursts and a single outage) and clipped to
``[min_period_s, max_period_s]``: an input slowing to below 1/``max_period_s`` does not stretch its
own timeout and is flagged stale. Until ``min_intervals`` intervals are seen the timeout uses
``max_period_s``.
"""

from __future__ import annotations

import enum
import math
from collections import deque
from dataclasses import dataclass
from typing import Any

from roadest_can.pickling import reduce_dataclass

#: observations between two updates of the learned period
_UPDATE_EVERY = 5


class InputState(enum.Enum):
    FRESH = "fresh"
    STALE = "stale"
    NEVER_SEEN = "never_seen"
    #: not configured at all (a signal map without torque)
    ABSENT = "absent"


@dataclass(frozen=True)
class FreshnessConfig:
    #: timeout in periods
    timeout_factor: float = 10.0
    #: s; fixed period (None: learn it from the traffic)
    period_s: float | None = None
    #: s; bounds of a learned period (20 Hz is the slowest input that still counts as live)
    min_period_s: float = 0.0005
    max_period_s: float = 0.05
    #: inter-arrival times kept for the median
    window: int = 15
    #: intervals needed before the learned period is used
    min_intervals: int = 3

    def __post_init__(self) -> None:
        if not (self.timeout_factor > 1.0 and math.isfinite(self.timeout_factor)):
            raise ValueError(f"timeout_factor must be > 1, got {self.timeout_factor}")
        if self.period_s is not None and not (0.0 < self.period_s < math.inf):
            raise ValueError(f"period_s must be > 0, got {self.period_s}")
        if not 0.0 < self.min_period_s <= self.max_period_s < math.inf:
            raise ValueError("need 0 < min_period_s <= max_period_s")
        if self.window < 1 or not 1 <= self.min_intervals <= self.window:
            raise ValueError("need window >= 1 and 1 <= min_intervals <= window")

    def __reduce__(self) -> tuple[Any, tuple[Any, ...]]:
        return reduce_dataclass(self)  # compiled: pickle through __init__


@dataclass(frozen=True)
class InputValidity:
    state: InputState
    #: s since the last accepted frame (None when never seen or absent)
    age_s: float | None
    #: s; the period in use (configured or learned)
    period_s: float
    #: s
    timeout_s: float

    @property
    def fresh(self) -> bool:
        return self.state is InputState.FRESH

    def __reduce__(self) -> tuple[Any, tuple[Any, ...]]:
        return reduce_dataclass(self)  # compiled: pickle through __init__


class Freshness:
    """Arrival times of one input's accepted frames."""

    __slots__ = ("config", "last_t_s", "_intervals", "_period_s", "_timeout_s", "_until_update")

    def __init__(self, config: FreshnessConfig | None = None) -> None:
        self.config = config or FreshnessConfig()
        self.last_t_s: float | None = None
        self._intervals: deque[float] = deque(maxlen=self.config.window)
        self._update()

    def _update(self) -> None:
        """Re-take the period (configured, or the clipped median of the intervals) and timeout."""
        cfg = self.config
        intervals = self._intervals
        n = len(intervals)
        period_s = cfg.period_s
        if period_s is None:
            if n < cfg.min_intervals:
                period_s = cfg.max_period_s
            else:
                ordered = sorted(intervals)
                mid = n // 2
                period_s = ordered[mid] if n & 1 else 0.5 * (ordered[mid - 1] + ordered[mid])
                if period_s < cfg.min_period_s:  # clipped (min_period_s <= max_period_s)
                    period_s = cfg.min_period_s
                elif period_s > cfg.max_period_s:
                    period_s = cfg.max_period_s
        self._period_s = period_s
        self._timeout_s = cfg.timeout_factor * period_s  # read on every frame
        # the median is re-taken every few frames (it is on the hot path), always while learning:
        # while the next interval leaves at most ``min_intervals`` of them
        learning = min(n + 1, cfg.window) <= cfg.min_intervals
        self._until_update = 1 if learning else _UPDATE_EVERY

    @property
    def period_s(self) -> float:
        return self._period_s

    @property
    def timeout_s(self) -> float:
        return self._timeout_s

    def is_stale(self, t_s: float) -> bool:
        """True if a frame was seen but none in the last timeout before ``t_s``."""
        last = self.last_t_s
        return last is not None and t_s - last > self._timeout_s

    def is_fresh(self, t_s: float) -> bool:
        """``validity(t_s).fresh`` without building the record."""
        last = self.last_t_s
        return last is not None and t_s - last <= self._timeout_s

    def observe(self, t_s: float) -> None:
        """Record an accepted frame at ``t_s`` (not earlier than the previous one)."""
        last = self.last_t_s
        self.last_t_s = t_s
        if last is not None:
            # an outage is one long interval among ``window``: the median ignores it
            self._intervals.append(t_s - last)
            self._until_update -= 1
            if not self._until_update:
                self._update()

    def restart(self) -> None:
        """Forget the last arrival (the time base changed); the learned period is kept."""
        self.last_t_s = None

    def validity(self, t_s: float) -> InputValidity:
        last = self.last_t_s
        timeout = self._timeout_s
        if last is None:
            return InputValidity(InputState.NEVER_SEEN, None, self._period_s, timeout)
        age = t_s - last
        state = InputState.FRESH if age <= timeout else InputState.STALE
        return InputValidity(state, age, self._period_s, timeout)


def absent() -> InputValidity:
    """The validity of an input that is not configured."""
    return InputValidity(InputState.ABSENT, None, math.nan, math.nan)
