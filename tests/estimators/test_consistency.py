"""The consistency monitor, and the gateway's honest status under a torque calibration error."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from roadest_can.estimators.consistency import ConsistencyMonitor, Inconsistency
from roadest_can.experiments.calibration import run_case

BOUNDS = (0.75, 4.0)


def _monitor() -> ConsistencyMonitor:
    return ConsistencyMonitor(
        BOUNDS, window_s=1.0, nis_limit=3.0, bias_limit=50.0, hold_s=5.0, limit_margin=0.01,
        gate_nis=30.0,
    )  # fmt: skip


def _feed(mon: ConsistencyMonitor, nu: np.ndarray, theta: float = 1.5, t0: float = 0.0) -> float:
    """Feed normalised innovations at 1 kHz (S = 0.1); returns the last time."""
    s = 0.1
    t = t0
    for k, value in enumerate(nu):
        t = t0 + k * 1e-3
        mon.observe(t, float(value) * math.sqrt(s), s, False, theta)
    return t


def test_white_innovations_never_fail() -> None:
    mon = _monitor()
    t = _feed(mon, np.random.default_rng(1).standard_normal(20_000))
    assert mon.degraded(t) == [] and all(n == 0 for n in mon.failures.values())
    assert mon.mean_nis == pytest.approx(1.0, abs=0.15)


def test_a_biased_innovation_fails_the_mean_test_and_holds() -> None:
    """0.3 sigma of bias: T = m^2 / V passes 50 within a second (V ~ 1/2000 at 1 kHz)."""
    mon = _monitor()
    rng = np.random.default_rng(2)
    t = _feed(mon, rng.standard_normal(2000) + 0.3)
    assert Inconsistency.BIAS in mon.degraded(t)
    t_white = _feed(mon, rng.standard_normal(4000), t0=t + 1e-3)
    assert Inconsistency.BIAS in mon.degraded(t_white)  # held for hold_s = 5 s after the last
    assert mon.degraded(t + 5.5) == []  # and then no more
    assert mon.failures[Inconsistency.BIAS] == 1


def test_too_large_innovations_fail_the_nis_test() -> None:
    mon = _monitor()
    t = _feed(mon, 2.5 * np.random.default_rng(3).standard_normal(3000))  # NIS mean 6.25
    assert Inconsistency.NIS in mon.degraded(t)


def test_theta_on_a_bound_fails_the_range_check() -> None:
    mon = _monitor()
    t = _feed(mon, np.random.default_rng(4).standard_normal(100), theta=BOUNDS[0])
    assert mon.degraded(t) == [Inconsistency.RANGE]
    mon2 = _monitor()
    t = _feed(mon2, np.random.default_rng(4).standard_normal(100), theta=BOUNDS[1] * 0.995)
    assert mon2.degraded(t) == [Inconsistency.RANGE]


def test_correct_data_through_the_gateway_stays_ok() -> None:
    """traction_steps with true inputs: no gate rejection, no monitor onset, mostly OK."""
    r = run_case("traction_steps", "true inputs")
    assert r.gated == 0 and r.inconsistencies == {}
    assert r.ok_share > 0.9 and r.cannot_tell_share == 0.0


def test_a_torque_signal_4_percent_high_is_not_reported_ok_with_a_wrong_class() -> None:
    """Issue 16 item 8: 1.2 N m traction, torque read 4 % high. Without the range and the
    monitor theta ran down to 0.3 with status OK and a wrong class for most of the run; now
    theta stays in the paper wheel's range [0.75, 4] and the wrong-class OK time is small."""
    r = run_case("traction_steps", "torque +4%", torque_scale=1.04)
    assert r.ok_wrong_class_share < 0.15, r
    assert r.ok_off_by_two_share == 0.0
    assert r.cannot_tell_share > 0.25  # the status says it


def test_without_the_monitor_the_same_run_claims_ok(tmp_path: Path) -> None:
    """The monitor is what makes the test above pass (it is not vacuous): switched off, the
    4 % run is OK with the wrong class for much longer."""
    config = Path(__file__).parents[2] / "configs" / "gateway.yaml"
    text = config.read_text().replace(
        "  noise_variance: 0.1 ",
        "  consistency: {nis_limit: 1.0e12, bias_limit: 1.0e12, limit_margin: 0.0, hold_s: 0.0}\n"
        "  noise_variance: 0.1 ",
    )
    off = tmp_path / "gateway.yaml"
    off.write_text(text)
    r = run_case("traction_steps", "torque +4%", torque_scale=1.04, gateway_config=off)
    assert r.inconsistencies.get("bias", 0) == 0
    assert r.ok_wrong_class_share > 0.3, r


def test_a_filter_restart_keeps_a_failed_check_held() -> None:
    """The filter restarts from the theta the check doubted: the hold outlives the restart."""
    mon = _monitor()
    t = _feed(mon, np.random.default_rng(5).standard_normal(100), theta=BOUNDS[0])
    mon.restart()
    assert mon.degraded(t + 1.0) == [Inconsistency.RANGE] and mon.mean_nis == 1.0
