"""The output rule under load: every RoadEstimate deadline is either sent or counted as skipped.

A loop that runs late does not burst the deadlines it missed (stale frames, back to back), it
sends one frame and counts the rest; EstimatorStatus carries the count (signal ``overruns``).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from roadest_can.gateway.assembly import build_core
from roadest_can.gateway.core import OutputSchedule
from roadest_can.gateway.scheduler import DeadlineScheduler
from roadest_can.protocol.codec import Encoder, decode_frame
from roadest_can.protocol.status import Status

T0_S = 1_700_000_000.0  #: wall-clock times as the live gateway sees them (spacing 2.4e-7 s)


def deadlines_up_to(schedule: OutputSchedule, first_s: float, last_s: float) -> int:
    # float spacing of 1.7e9 s is 2.4e-7 s: a thousandth of a period absorbs it
    return math.floor((last_s - first_s) / schedule.period_s + 1e-3) + 1


def test_ticks_on_the_grid_send_every_deadline_with_wall_clock_magnitudes() -> None:
    schedule = OutputSchedule(0.010)
    ticks = [T0_S + k * 0.001 for k in range(100_000)]  # 1 kHz loop, 100 s
    sent = [t for t in ticks if schedule.due(t)]
    assert len(sent) == 10_000 and schedule.skipped == 0
    # one per 10 ms, on the tick of its deadline: no drift over 100 s of float grid
    assert np.allclose(np.diff(sent), 0.010, atol=1e-6)


def test_a_late_loop_sends_once_and_counts_the_deadlines_it_skipped() -> None:
    rng = np.random.default_rng(7)
    schedule = OutputSchedule(0.010)
    n = 0
    ticks = []
    for _ in range(5_000):  # a 100 Hz loop that often skips one to five of its deadlines
        n += 1 + (int(rng.integers(1, 6)) if rng.random() < 0.3 else 0)
        ticks.append(T0_S + n * 0.010)
    sent = sum(schedule.due(tick) for tick in ticks)
    assert sent == len(ticks)  # a tick with any deadline passed sends exactly one
    assert schedule.skipped > 1_000
    assert sent + schedule.skipped == deadlines_up_to(schedule, ticks[0], ticks[-1])


def test_time_going_back_re_anchors_instead_of_stopping_the_outputs() -> None:
    schedule = OutputSchedule(0.010)
    assert all(schedule.due(T0_S + k * 0.010) for k in range(10))
    # the clock stepped back 5 s: outputs go on at once, nothing is counted as skipped
    assert all(schedule.due(T0_S - 5.0 + k * 0.010) for k in range(10))
    assert (schedule.sent, schedule.skipped) == (20, 0)


def test_restart_does_not_count_a_gap_as_skipped() -> None:
    schedule = OutputSchedule(0.010)
    assert schedule.due(T0_S) and schedule.due(T0_S + 0.010)
    schedule.restart()
    assert schedule.due(T0_S + 3600.0)
    assert (schedule.sent, schedule.skipped) == (3, 0)


class FakeClock:
    def __init__(self) -> None:
        self.now = 100.0

    def __call__(self) -> float:
        return self.now

    def sleep(self, seconds: float) -> None:
        self.now += seconds


def test_the_tick_time_is_its_deadline_so_jitter_within_a_period_loses_nothing() -> None:
    """A 100 Hz loop with a 10 ms output: ticks woken anywhere inside their period (the first
    one late, later ones early in theirs) each send their output; before, the grid was anchored
    at the first wake-up and an earlier wake-up missed its output."""
    rng = np.random.default_rng(3)
    clock = FakeClock()
    scheduler = DeadlineScheduler(0.010, clock=clock, sleep=clock.sleep)
    schedule = OutputSchedule(0.010)
    for k in range(2_000):
        scheduler.wait()
        assert scheduler.missed == 0
        schedule.due(T0_S + scheduler.deadline_s)
        clock.now += 0.009 if k == 0 else rng.uniform(0.0, 0.009)  # jitter, never a period
    assert (schedule.sent, schedule.skipped) == (2_000, 0)


def test_the_scheduler_reports_the_deadline_and_the_deadlines_it_skipped() -> None:
    clock = FakeClock()
    scheduler = DeadlineScheduler(0.010, clock=clock, sleep=clock.sleep)
    scheduler.wait()
    assert (scheduler.deadline_s, scheduler.missed) == (pytest.approx(100.010), 0)
    clock.now += 0.035  # the tick's work took 3.5 periods: the deadlines at 20 and 30 ms
    scheduler.wait()  # passed with no tick of their own; this tick is the one of 40 ms
    assert scheduler.missed == 2
    assert scheduler.deadline_s == pytest.approx(100.040)  # the newest deadline that passed
    assert scheduler.next_s == pytest.approx(100.050)


def test_estimator_status_carries_the_skipped_count_and_the_core_stats_it(config) -> None:
    core, enc = build_core(config), Encoder()
    statuses = []
    t = T0_S
    first_tick_s = None
    for k in range(400):
        core.on_frame(enc.wheel_torque(t, -1.5))
        core.on_frame(enc.wheel_speed(t, 100.0))
        step = 0.001 if k % 50 else 0.031  # every 50th tick the loop is 30 ms late
        t += step
        first_tick_s = first_tick_s or t
        statuses += [decode_frame(m)[1] for m in core.tick(t) if m.arbitration_id == 0x301]
    stats = core.stats()
    # 7 stalls of 31 ms: each spans 3 or 4 deadlines, of which the tick after it sends one
    assert 7 * 2 <= stats.estimates_skipped <= 7 * 3
    assert stats.estimates_sent + stats.estimates_skipped == deadlines_up_to(
        core.estimates, first_tick_s, t
    )
    assert statuses[-1]["overruns"] == stats.estimates_skipped % 256


def test_an_unhealthy_link_makes_the_estimate_degraded(config) -> None:
    core, enc = build_core(config), Encoder()
    t = T0_S
    # a free-rolling wheel (no torque, constant speed): data the model fits, so only the link
    # can make it DEGRADED (a constant speed under a brake torque fails the consistency monitor)
    for _ in range(600):
        core.on_frame(enc.wheel_torque(t, 0.0))
        core.on_frame(enc.wheel_speed(t, 100.0))
        t += 0.001
        core.tick(t)
    healthy = core.last.status
    for _ in range(20):  # two estimate cycles with the link down
        core.on_frame(enc.wheel_torque(t, 0.0))
        core.on_frame(enc.wheel_speed(t, 100.0))
        t += 0.001
        core.tick(t, link_healthy=False)
    assert healthy is not Status.DEGRADED and core.last.status is Status.DEGRADED


def test_carry_over_keeps_counters_and_the_schedule_across_a_reload(config) -> None:
    old, enc = build_core(config), Encoder()
    t = T0_S
    for k in range(300):
        old.on_frame(enc.wheel_speed(t, 100.0) if k else enc.wheel_torque(t, -1.5))
        t += 0.001 if k % 100 else 0.021
        old.tick(t)
    before = old.stats()
    assert before.accepted > 0 and before.estimates_skipped > 0
    new = build_core(config)
    new.carry_over(old)
    assert new.stats() == before
    new.tick(t + 0.001)  # the grid goes on: no spurious skip and no early frame
    assert new.stats().estimates_skipped == before.estimates_skipped
