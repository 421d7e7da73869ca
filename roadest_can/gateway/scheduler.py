"""Fixed-rate deadlines (``next += period``) and the measurement of how late each tick ran.

The scheduler is the only place in the gateway that reads the clock; it hands the tick's time to
everything else. Deadlines are absolute, so a late tick does not shift the ones after it (no drift,
as python-can's periodic sender does it); a tick that is a whole period or more late counts as an
overrun and the schedule skips ahead instead of bursting to catch up.
"""

from __future__ import annotations

import ctypes
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

#: linux/prctl.h
PR_SET_TIMERSLACK = 29
#: s; the longest single sleep of :meth:`DeadlineScheduler.wait` (how often it polls for a stop)
STOP_POLL_S = 0.05


@dataclass(frozen=True)
class LatenessSummary:
    """Lateness of ticks after their deadline, over the recent window [s]."""

    ticks: int
    overruns: int
    p50_s: float
    p99_s: float
    max_s: float


class LatenessStats:
    """Counts ticks and overruns; keeps the last ``window`` lateness values for percentiles.

    The window is a ring of floats in a numpy array, so a summary (the status file's, every
    second) partitions it in place of copying 10,000 values out of a deque first."""

    def __init__(self, window: int = 10_000) -> None:
        self.ticks = 0
        self.overruns = 0
        self.max_s = 0.0
        self._recent = np.zeros(window)
        self._window = window

    def record(self, lateness_s: float, overrun: bool) -> None:
        self._recent[self.ticks % self._window] = lateness_s
        self.ticks += 1
        self.overruns += overrun
        if lateness_s > self.max_s:
            self.max_s = lateness_s

    def summary(self) -> LatenessSummary:
        n = min(self.ticks, self._window)
        if n == 0:
            return LatenessSummary(self.ticks, self.overruns, 0.0, 0.0, self.max_s)
        p50, p99 = _percentiles(self._recent[:n], (50.0, 99.0))
        return LatenessSummary(self.ticks, self.overruns, p50, p99, self.max_s)


def _percentiles(values: np.ndarray, q: tuple[float, ...]) -> list[float]:
    """``np.percentile(values, q)`` (its default, linear interpolation between the two order
    statistics around ``(n - 1) q / 100``) from one partition of a copy of ``values``."""
    n = len(values)
    ranks = [(n - 1) * p / 100.0 for p in q]
    below = [int(r) for r in ranks]
    kth = sorted({k for b in below for k in (b, min(b + 1, n - 1))})
    part = np.partition(values, kth)
    out = []
    for r, b in zip(ranks, below, strict=True):
        lo = float(part[b])
        hi = float(part[min(b + 1, n - 1)])
        out.append(lo + (hi - lo) * (r - b))
    return out


def set_timer_slack(slack_ns: int) -> bool:
    """Set the calling thread's timer slack (``prctl(PR_SET_TIMERSLACK)``; 0 restores the
    default). Linux lets a sleep end up to the slack later than asked, 50 us by default, which
    is a twentieth of a 1 kHz period. False where it is not available."""
    if not sys.platform.startswith("linux"):
        return False
    try:
        libc = ctypes.CDLL(None, use_errno=True)
        return int(libc.prctl(PR_SET_TIMERSLACK, ctypes.c_ulong(slack_ns), 0, 0, 0)) == 0
    except (OSError, AttributeError):
        return False


class DeadlineScheduler:
    """Waits for absolute deadlines ``t0 + k*period`` on a monotonic clock.

    ``clock`` and ``sleep`` are injectable so tests can drive it without real time.
    """

    def __init__(
        self,
        period_s: float,
        clock: Callable[[], float] = time.monotonic,
        sleep: Callable[[float], None] = time.sleep,
    ) -> None:
        if not period_s > 0:
            raise ValueError(f"period must be > 0 s, got {period_s}")
        self.period_s = period_s
        self._clock = clock
        self._sleep = sleep
        self.next_s = clock() + period_s
        #: the deadline of the tick that :meth:`wait` last returned for (the newest one that had
        #: passed when it woke): the tick's time on the schedule's grid, whatever its lateness
        self.deadline_s = self.next_s - period_s
        self.missed = 0  #: deadlines the last :meth:`wait` skipped (it woke that many periods late)
        self.stats = LatenessStats()

    def wait(self, should_stop: Callable[[], bool] | None = None) -> float:
        """Sleep until the next deadline; return the clock reading at wake-up.

        After it returns, :attr:`deadline_s` is the tick's deadline and :attr:`missed` the
        deadlines skipped before it.

        ``should_stop`` is polled while sleeping at most every 50 ms (long periods stay
        interruptible by signals).
        """
        # one clock reading a pass, the last one is the wake-up time: a tick at 100 Hz reads the
        # clock twice and sleeps once, straight to its deadline
        while True:
            now = self._clock()
            remaining = self.next_s - now
            if remaining <= 0 or (should_stop is not None and should_stop()):
                break
            self._sleep(remaining if remaining < STOP_POLL_S else STOP_POLL_S)
        lateness = -remaining
        # deadlines that passed entirely while this tick was late: skipped, not run back to back
        missed = int(lateness // self.period_s) if lateness >= self.period_s else 0
        self.stats.record(max(lateness, 0.0), missed > 0)
        self.deadline_s = self.next_s + missed * self.period_s
        self.missed = missed
        self.next_s = self.deadline_s + self.period_s
        return now
