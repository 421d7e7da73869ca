"""Freshness: 100 Hz and 1 kHz inputs are valid by default; a stale input is flagged."""

from __future__ import annotations

import numpy as np
import pytest

from roadest_can.protocol import FreshnessConfig, InputState
from roadest_can.protocol.freshness import Freshness


def feed(
    fresh: Freshness, period_s: float, n: int, jitter_s: float = 0.0, t0: float = 0.0
) -> float:
    rng = np.random.default_rng(7)
    t = t0
    for _ in range(n):
        fresh.observe(t)
        t += period_s + float(rng.uniform(-jitter_s, jitter_s))
    return t - period_s


@pytest.mark.parametrize("period_s", [0.001, 0.01, 0.0125, 0.02])
def test_default_config_learns_period_and_stays_fresh_between_frames(period_s) -> None:
    fresh = Freshness()
    last = feed(fresh, period_s, 200, jitter_s=0.1 * period_s)
    assert fresh.period_s == pytest.approx(period_s, rel=0.1)
    assert fresh.validity(last + 0.99 * period_s).state is InputState.FRESH
    assert fresh.validity(last + 5 * period_s).state is InputState.FRESH  # a few lost frames


@pytest.mark.parametrize("period_s", [0.001, 0.01])
def test_stale_after_ten_periods(period_s) -> None:
    fresh = Freshness()
    last = feed(fresh, period_s, 50)
    assert fresh.timeout_s == pytest.approx(10 * period_s)
    assert fresh.validity(last + 9.9 * period_s).fresh
    stale = fresh.validity(last + 10.1 * period_s)
    assert stale.state is InputState.STALE and stale.age_s == pytest.approx(10.1 * period_s)


def test_never_seen_and_startup_grace() -> None:
    fresh = Freshness()
    assert fresh.validity(5.0).state is InputState.NEVER_SEEN
    fresh.observe(1.0)
    # before the period is learned the timeout is 10 x max_period_s (0.5 s)
    assert fresh.validity(1.4).fresh and not fresh.validity(1.6).fresh


def test_slow_sender_is_stale_between_frames() -> None:
    fresh = Freshness()
    last = feed(fresh, 1.0, 20)  # 1 Hz: the learned period is clipped to max_period_s
    assert fresh.period_s == FreshnessConfig().max_period_s
    assert fresh.validity(last + 0.9).state is InputState.STALE


def test_one_outage_does_not_stretch_the_timeout() -> None:
    fresh = Freshness()
    last = feed(fresh, 0.01, 30)
    fresh.observe(last + 2.0)  # the input came back after 2 s
    assert fresh.period_s == pytest.approx(0.01)


def test_configured_period() -> None:
    fresh = Freshness(FreshnessConfig(period_s=0.02, timeout_factor=5))
    fresh.observe(0.0)
    assert fresh.timeout_s == pytest.approx(0.1)
    assert fresh.validity(0.099).fresh and not fresh.validity(0.101).fresh


@pytest.mark.parametrize(
    "kwargs", [{"timeout_factor": 1.0}, {"period_s": 0.0}, {"min_period_s": 1.0}, {"window": 0}]
)
def test_bad_config(kwargs) -> None:
    with pytest.raises(ValueError):
        FreshnessConfig(**kwargs)
