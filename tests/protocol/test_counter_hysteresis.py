"""Counter supervision: repeated, OK, some lost, wrong sequence, and resync."""

from __future__ import annotations

import pytest

from roadest_can.protocol import CounterConfig, CounterSupervisor, CounterVerdict

V = CounterVerdict


def run(sup: CounterSupervisor, counters: list[int]) -> list[CounterVerdict]:
    out = []
    for c in counters:
        verdict = sup.check(c)
        if verdict.accepted:
            sup.commit(c)
        out.append(verdict)
    return out


def test_sequence_with_wrap() -> None:
    sup = CounterSupervisor()
    assert run(sup, [14, 15, 0, 1]) == [V.INITIAL, V.OK, V.OK, V.OK]


def test_repeated_is_rejected_and_changes_nothing() -> None:
    sup = CounterSupervisor()
    assert run(sup, [3, 3, 3, 4]) == [V.INITIAL, V.REPEATED, V.REPEATED, V.OK]


def test_lost_frames_up_to_max_delta_are_accepted() -> None:
    sup = CounterSupervisor(CounterConfig(max_delta=3))
    assert run(sup, [0, 2, 5, 9]) == [V.INITIAL, V.OK_SOME_LOST, V.OK_SOME_LOST, V.WRONG_SEQUENCE]


def test_jump_needs_resync_before_accepting() -> None:
    sup = CounterSupervisor(CounterConfig(max_delta=1, sync_frames=2))
    verdicts = run(sup, [0, 1, 7, 8, 9, 10, 11])
    assert verdicts == [V.INITIAL, V.OK, V.WRONG_SEQUENCE, V.SYNC, V.SYNC, V.OK, V.OK]


def test_resync_restarts_when_sequence_breaks_again() -> None:
    sup = CounterSupervisor(CounterConfig(max_delta=3, sync_frames=2))
    verdicts = run(sup, [0, 8, 9, 11, 12, 13, 14])
    # 11 is a step of 2 during the resync: the sync count starts over
    assert verdicts == [V.INITIAL, V.WRONG_SEQUENCE, V.SYNC, V.SYNC, V.SYNC, V.SYNC, V.OK]


def test_reset_makes_next_frame_initial() -> None:
    sup = CounterSupervisor()
    run(sup, [0, 1])
    sup.reset()
    assert run(sup, [9]) == [V.INITIAL]


@pytest.mark.parametrize("kwargs", [{"modulus": 1}, {"max_delta": 0}, {"max_delta": 16}])
def test_bad_config(kwargs) -> None:
    with pytest.raises(ValueError):
        CounterConfig(**kwargs)
