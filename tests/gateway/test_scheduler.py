"""DeadlineScheduler on an injected clock, and the loop thread's timer slack."""

from __future__ import annotations

import ctypes
import sys
import threading

import pytest

from roadest_can.gateway.scheduler import DeadlineScheduler, LatenessStats, set_timer_slack

PR_GET_TIMERSLACK = 30


class FakeClock:
    def __init__(self) -> None:
        self.now = 100.0
        self.sleeps: list[float] = []

    def __call__(self) -> float:
        return self.now

    def sleep(self, seconds: float) -> None:
        self.sleeps.append(seconds)
        self.now += seconds


def test_deadlines_are_absolute_and_overruns_skip_ahead() -> None:
    clock = FakeClock()
    sched = DeadlineScheduler(0.001, clock=clock, sleep=clock.sleep)
    assert sched.wait() == pytest.approx(100.001)
    clock.now += 0.0004  # the tick's work took 0.4 ms: the next wait is 0.6 ms
    assert sched.wait() == pytest.approx(100.002)
    assert clock.sleeps[-1] == pytest.approx(0.0006)
    clock.now += 0.0035  # 3.5 ms of work: two deadlines missed, none run back to back
    woke = sched.wait()
    assert woke == pytest.approx(100.0055)
    assert sched.next_s == pytest.approx(100.006)
    stats = sched.stats.summary()
    assert (stats.ticks, stats.overruns) == (3, 1)
    assert stats.max_s == pytest.approx(0.0025)


def test_lateness_percentiles_cover_the_last_window_only() -> None:
    stats = LatenessStats(window=4)
    assert stats.summary().p99_s == 0.0
    for late_ms in (1.0, 3.0):
        stats.record(late_ms * 1e-3, overrun=False)
    assert stats.summary().p50_s == pytest.approx(2e-3)  # a part-filled window: its values only
    for late_ms in (9.0, 4.0, 5.0, 6.0, 7.0):  # wraps: 1, 3 and 9 leave the window
        stats.record(late_ms * 1e-3, overrun=late_ms > 8)
    summary = stats.summary()
    assert summary.p50_s == pytest.approx(5.5e-3)
    assert summary.p99_s == pytest.approx(6.97e-3)
    assert (summary.ticks, summary.overruns, summary.max_s) == (7, 1, pytest.approx(9e-3))


def test_a_stop_request_ends_a_long_wait() -> None:
    clock = FakeClock()
    sched = DeadlineScheduler(10.0, clock=clock, sleep=clock.sleep)
    calls = []
    sched.wait(lambda: calls.append(1) or len(calls) > 3)
    assert max(clock.sleeps) <= 0.05 and len(clock.sleeps) == 3


def test_period_must_be_positive() -> None:
    with pytest.raises(ValueError):
        DeadlineScheduler(0.0)


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="prctl is Linux only")
def test_timer_slack_is_set_for_the_calling_thread_only() -> None:
    libc = ctypes.CDLL(None)
    assert set_timer_slack(40_000)  # this thread's own value (other tests may have set it)
    seen: dict[str, int] = {}

    def loop_thread() -> None:
        assert set_timer_slack(1000)
        seen["loop"] = libc.prctl(PR_GET_TIMERSLACK, 0, 0, 0, 0)

    worker = threading.Thread(target=loop_thread)
    worker.start()
    worker.join()
    assert seen["loop"] == 1000
    assert libc.prctl(PR_GET_TIMERSLACK, 0, 0, 0, 0) == 40_000  # this thread kept its own
