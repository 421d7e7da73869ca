"""Metrics on synthetic arrays whose exact values are known in closed form."""

from __future__ import annotations

import math

import numpy as np
import pytest

from roadest_can.errors import InvalidInputError
from roadest_can.experiments.metrics import (
    integral_square_error,
    rms_error,
    score_run,
    settling_time_s,
)


def _grid(duration_s: float = 6.0, rate_hz: float = 1000.0) -> np.ndarray:
    return np.arange(int(duration_s * rate_hz) + 1) / rate_hz


def _paper_like_theta(t: np.ndarray) -> np.ndarray:
    """1 until 2 s, 1.25 until 4 s, then a ramp (so the settling window is [2, 4) s)."""
    theta = np.where(t < 2.0, 1.0, 1.25)
    return np.where(t >= 4.0, 1.25 + 0.1 * (t - 4.0), theta)


def test_ise_of_a_constant_error_is_error_squared_times_duration() -> None:
    t = _grid(3.0)
    assert integral_square_error(t, np.ones_like(t), np.full_like(t, 0.7)) == pytest.approx(
        0.09 * 3.0, rel=1e-12
    )


def test_ise_of_a_linear_error_matches_the_integral() -> None:
    t = _grid(2.0)
    # integral_0^2 t^2 dt = 8/3; trapezoid error is h^2 * T / 6 * f'' = tiny at 1 ms
    assert integral_square_error(t, t, np.zeros_like(t)) == pytest.approx(8.0 / 3.0, rel=1e-6)


def test_ise_does_not_depend_on_the_sample_rate() -> None:
    fine, coarse = _grid(4.0, 1000.0), _grid(4.0, 100.0)
    a = integral_square_error(fine, np.sin(fine), np.zeros_like(fine))
    b = integral_square_error(coarse, np.sin(coarse), np.zeros_like(coarse))
    assert a == pytest.approx(b, rel=1e-4)


def test_rms_error_of_a_sine_is_one_over_root_two() -> None:
    t = np.linspace(0.0, 2.0 * math.pi * 10, 20001)
    assert rms_error(t, np.sin(t), np.zeros_like(t)) == pytest.approx(1 / math.sqrt(2), rel=1e-6)


def test_settling_time_of_an_exponential_approach() -> None:
    t = _grid()
    theta = _paper_like_theta(t)
    tau = 0.1
    # estimate tracks 1.0 exactly, then approaches 1.25 as 1.25 - 0.25*exp(-(t-2)/tau)
    est = np.where(t < 2.0, 1.0, 1.25 - 0.25 * np.exp(-(t - 2.0) / tau))
    # |err| = 0.25 exp(-s/tau) <= 0.05 * 1.25  <=>  s >= tau * ln(0.25 / 0.0625)
    expected = tau * math.log(4.0)
    got = settling_time_s(t, theta, est)
    assert got is not None
    assert got == pytest.approx(expected, abs=1.5e-3)  # one sample


def test_settling_ignores_errors_after_the_constant_segment() -> None:
    t = _grid()
    theta = _paper_like_theta(t)
    est = theta.copy()
    est[t > 4.0] += 1.0  # far off during the ramp: outside the settling window
    assert settling_time_s(t, theta, est) == pytest.approx(0.0)


def test_a_late_excursion_restarts_the_settling_clock() -> None:
    t = _grid()
    theta = _paper_like_theta(t)
    est = theta.copy()
    est[(t > 3.0) & (t < 3.2)] += 0.2
    got = settling_time_s(t, theta, est)
    assert got is not None
    assert got == pytest.approx(1.2, abs=1.5e-3)


def test_settling_time_is_none_when_never_settled_or_no_step() -> None:
    t = _grid()
    theta = _paper_like_theta(t)
    assert settling_time_s(t, theta, theta + 0.5) is None
    est = theta.copy()
    est[(t > 3.99) & (t <= 4.0)] += 0.5  # the last samples of the window are outside
    assert settling_time_s(t, theta, est) is None
    est = theta.copy()
    est[(t > 2.0) & (t < 3.95)] += 0.5  # in the band only for the last 50 ms: not settled
    assert settling_time_s(t, theta, est) is None
    assert settling_time_s(t, theta, est, min_hold_s=0.01) == pytest.approx(1.95)
    flat = np.ones_like(t)
    assert settling_time_s(t, flat, flat) is None


def test_score_run_collects_every_metric() -> None:
    t = _grid(4.0)
    x_true = np.column_stack([np.full_like(t, 10.0), np.full_like(t, 40.0), np.zeros_like(t)])
    x_hat = x_true + np.array([0.1, 0.0, -0.002])
    theta = _paper_like_theta(t)
    metrics = score_run(t, x_true, theta, x_hat, theta + 0.01)
    assert metrics.ise_theta == pytest.approx(1e-4 * 4.0)
    assert metrics.rmse_v == pytest.approx(0.1)
    assert metrics.rmse_z == pytest.approx(0.002)
    assert metrics.final_theta_error == pytest.approx(0.01)
    assert metrics.settling_time_s == pytest.approx(0.0)
    assert set(metrics.as_dict()) == {
        "ise_theta",
        "rmse_v",
        "rmse_z",
        "final_theta_error",
        "settling_time_s",
        "theta_noise_std",
    }
    assert metrics.theta_noise_std == pytest.approx(0.0, abs=1e-12)


def test_theta_noise_is_the_tail_spread_without_the_bias() -> None:
    t = _grid(4.0)
    x = np.zeros((t.size, 3))
    theta = np.ones_like(t)
    rng = np.random.default_rng(3)
    est = theta + 0.3 + np.where(t >= 3.0, rng.normal(0.0, 0.05, t.size), 1.0 * t)
    metrics = score_run(t, x, theta, x, est)
    assert metrics.theta_noise_std == pytest.approx(0.05, rel=0.1)


@pytest.mark.parametrize(
    ("t", "truth", "estimate"),
    [
        ([0.0, 1.0, 2.0], [1.0, float("nan"), 1.0], [1.0, 1.0, 1.0]),
        ([0.0, 1.0, 2.0], [1.0, 1.0, 1.0], [1.0, float("inf"), 1.0]),
        ([0.0, 2.0, 1.0], [1.0, 1.0, 1.0], [1.0, 1.0, 1.0]),
        ([0.0, 1.0, 2.0], [1.0, 1.0], [1.0, 1.0, 1.0]),
        ([0.0], [1.0], [1.0]),
    ],
)
def test_bad_arrays_are_rejected(t: list[float], truth: list[float], estimate: list[float]) -> None:
    with pytest.raises(InvalidInputError):
        integral_square_error(t, truth, estimate)
