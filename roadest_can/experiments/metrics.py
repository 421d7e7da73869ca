"""Scores of one estimator run against the truth: ISE of theta, RMSE of v and z, settling time.

All functions take sampled arrays on a common time grid ``t_s`` (strictly increasing, not
necessarily uniform) and integrate with the trapezoidal rule, so the numbers do not depend on the
sample rate beyond discretisation error.

**Noise** of the theta estimate: the standard deviation (bias removed) of ``theta_hat - theta``
over the last quarter of the run, where the estimate has had time to converge.

**Settling time** (after the theta step at ``step_time_s``, 2 s in the paper's scenario): the
analysis window is the constant-theta segment that follows the step, from ``step_time_s`` to
the next change of the true theta (or the end of the run). The band is ``tolerance`` times the
true theta just after the step (5 % by default). The settling time is ``t* - step_time_s`` for the
first sample time ``t*`` in the window from which ``|theta_hat - theta|`` stays within the band up
to the end of the window, provided at least ``min_hold_s`` of the window is left after ``t*``
(settling on the window's last few samples says nothing); ``None`` if it never settles in the
window that way or if there is no step at ``step_time_s``.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from roadest_can.errors import InvalidInputError

#: relative change of the true theta that counts as a step or as the end of a constant segment
_THETA_CHANGE_REL = 1.0e-9


def _as_series(name: str, values: ArrayLike, n: int | None = None) -> NDArray[np.float64]:
    arr = np.asarray(values, dtype=float)
    if arr.ndim != 1:
        raise InvalidInputError(f"{name}: expected a 1-D array, got shape {arr.shape}")
    if n is not None and arr.shape[0] != n:
        raise InvalidInputError(f"{name}: expected {n} samples, got {arr.shape[0]}")
    if not np.all(np.isfinite(arr)):
        raise InvalidInputError(f"{name}: contains NaN or inf")
    return arr


def _time_grid(t_s: ArrayLike) -> NDArray[np.float64]:
    t = _as_series("t_s", t_s)
    if t.shape[0] < 2:
        raise InvalidInputError("t_s: need at least 2 samples")
    if np.any(np.diff(t) <= 0.0):
        raise InvalidInputError("t_s: must be strictly increasing")
    return t


def integral_square_error(t_s: ArrayLike, truth: ArrayLike, estimate: ArrayLike) -> float:
    """``integral (truth - estimate)^2 dt`` over the whole of ``t_s`` (trapezoidal)."""
    t = _time_grid(t_s)
    err = _as_series("truth", truth, t.shape[0]) - _as_series("estimate", estimate, t.shape[0])
    return float(np.trapezoid(err * err, t))


def rms_error(t_s: ArrayLike, truth: ArrayLike, estimate: ArrayLike) -> float:
    """Time-weighted root mean square error, ``sqrt(ISE / duration)``."""
    t = _time_grid(t_s)
    return math.sqrt(integral_square_error(t, truth, estimate) / float(t[-1] - t[0]))


def settling_time_s(
    t_s: ArrayLike,
    theta: ArrayLike,
    theta_hat: ArrayLike,
    *,
    step_time_s: float = 2.0,
    tolerance: float = 0.05,
    min_hold_s: float = 0.1,
) -> float | None:
    """Time after the step at ``step_time_s`` until ``theta_hat`` stays in the band (module doc)."""
    if not 0.0 < tolerance < 1.0:
        raise InvalidInputError(f"tolerance: must be in (0, 1), got {tolerance!r}")
    t = _time_grid(t_s)
    truth = _as_series("theta", theta, t.shape[0])
    est = _as_series("theta_hat", theta_hat, t.shape[0])
    before = np.nonzero(t < step_time_s)[0]
    after = np.nonzero(t >= step_time_s)[0]
    if before.size == 0 or after.size == 0:
        return None
    theta_before, theta_after = truth[before[-1]], truth[after[0]]
    scale = max(abs(theta_before), abs(theta_after))
    if abs(theta_after - theta_before) <= _THETA_CHANGE_REL * scale:
        return None
    window = after
    changed = np.nonzero(np.abs(truth[after] - theta_after) > _THETA_CHANGE_REL * scale)[0]
    if changed.size:
        window = after[: changed[0]]
    band = tolerance * abs(theta_after)
    outside = np.nonzero(np.abs(est[window] - truth[window]) > band)[0]
    first_in = 0 if outside.size == 0 else int(outside[-1]) + 1
    if first_in >= window.size or t[window[-1]] - t[window[first_in]] < min_hold_s:
        return None
    return float(t[window[first_in]] - step_time_s)


@dataclass(frozen=True)
class RunMetrics:
    """The scores of one run; ``settling_time_s`` is ``None`` when undefined (module doc)."""

    ise_theta: float  #: s, integral of (theta - theta_hat)^2
    rmse_v: float  #: m/s
    rmse_z: float  #: m
    final_theta_error: float  #: theta_hat - theta at the last sample
    settling_time_s: float | None  #: s after the step
    theta_noise_std: float  #: std of theta_hat - theta over the last quarter of the run

    def as_dict(self) -> dict[str, float | None]:
        return asdict(self)


def score_run(
    t_s: ArrayLike,
    x_true: ArrayLike,
    theta: ArrayLike,
    x_hat: ArrayLike,
    theta_hat: ArrayLike,
    *,
    step_time_s: float = 2.0,
    tolerance: float = 0.05,
) -> RunMetrics:
    """Score estimated states ``x_hat`` (N, 3: v, omega, z) and ``theta_hat`` against the truth."""
    t = _time_grid(t_s)
    xt, xh = np.asarray(x_true, dtype=float), np.asarray(x_hat, dtype=float)
    for name, arr in (("x_true", xt), ("x_hat", xh)):
        if arr.shape != (t.shape[0], 3):
            raise InvalidInputError(f"{name}: expected shape ({t.shape[0]}, 3), got {arr.shape}")
    est = _as_series("theta_hat", theta_hat, t.shape[0])
    truth = _as_series("theta", theta, t.shape[0])
    return RunMetrics(
        ise_theta=integral_square_error(t, truth, est),
        rmse_v=rms_error(t, xt[:, 0], xh[:, 0]),
        rmse_z=rms_error(t, xt[:, 2], xh[:, 2]),
        final_theta_error=float(est[-1] - truth[-1]),
        settling_time_s=settling_time_s(
            t, truth, est, step_time_s=step_time_s, tolerance=tolerance
        ),
        theta_noise_std=float(np.std((est - truth)[-max(2, t.shape[0] // 4) :])),
    )
