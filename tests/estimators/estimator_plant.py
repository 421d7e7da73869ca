"""A small truth plant for the estimator tests: RK4 on ``lugre.derivatives``, ZOH torque and theta.

Independent of ``roadest_can.physics.simulator`` on purpose (the estimators are tested against the
bare model); 1 ms RK4 substeps make it far more accurate than the estimators' discretisation.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from roadest_can.physics import lugre
from roadest_can.physics.params import VehicleParams


@dataclass(frozen=True)
class Run:
    t_s: np.ndarray  #: (N,)
    x: np.ndarray  #: (N, 3) truth v, omega, z
    u: np.ndarray  #: (N,) torque from t_k to t_k+1
    theta: np.ndarray  #: (N,)
    y: np.ndarray  #: (N,) omega + noise


def _rk4(x, u, theta, h, p):
    f = lugre.derivatives
    k1 = f(*x, u, theta, p)
    k2 = f(*(a + 0.5 * h * b for a, b in zip(x, k1, strict=True)), u, theta, p)
    k3 = f(*(a + 0.5 * h * b for a, b in zip(x, k2, strict=True)), u, theta, p)
    k4 = f(*(a + h * b for a, b in zip(x, k3, strict=True)), u, theta, p)
    return tuple(
        a + h / 6.0 * (b + 2.0 * c + 2.0 * d + e)
        for a, b, c, d, e in zip(x, k1, k2, k3, k4, strict=True)
    )


def simulate(
    p: VehicleParams,
    theta_at: Callable[[float], float],
    torque_at: Callable[[float], float],
    *,
    duration_s: float,
    rate_hz: float = 1000.0,
    v0_m_s: float = 30.0,
    noise_variance: float = 0.0,
    seed: int = 0,
    substep_s: float = 1e-3,
) -> Run:
    n = int(round(duration_s * rate_hz)) + 1
    t = np.arange(n) / rate_hz
    x = np.empty((n, 3))
    u = np.array([torque_at(tk) for tk in t])
    theta = np.array([theta_at(tk) for tk in t])
    state = (v0_m_s, v0_m_s / p.r, 0.0)
    dt = 1.0 / rate_hz
    m = max(1, math.ceil(dt / substep_s - 1e-9))
    for k in range(n):
        x[k] = state
        for _ in range(m):
            state = _rk4(state, u[k], theta[k], dt / m, p)
            if u[k] < 0 and state[1] < 0:  # the tests never lock a wheel; keep omega >= 0 anyway
                state = (state[0], 0.0, state[2])
    rng = np.random.default_rng(seed)
    y = x[:, 1] + (rng.normal(0.0, math.sqrt(noise_variance), n) if noise_variance > 0 else 0.0)
    return Run(t, x, u, theta, y)


def paper_theta(t_s: float) -> float:
    """Dry 1.0, step to wet 1.25 at 2 s, smooth to snow 1.667 over 4-9 s (the paper's profile)."""
    if t_s < 2.0:
        return 1.0
    if t_s < 4.0:
        return 1.25
    if t_s < 9.0:
        return 1.25 + (1.667 - 1.25) * 0.5 * (1.0 - math.cos(math.pi * (t_s - 4.0) / 5.0))
    return 1.667


def braking(t_s: float) -> float:
    ramp = min(t_s / 0.2, 1.0)
    return -1.6 * ramp + (0.2 * math.sin(2 * math.pi * (t_s - 0.2)) if t_s >= 0.2 else 0.0)


def traction(t_s: float) -> float:
    return -braking(t_s)


def run_through(est, run: Run) -> tuple[np.ndarray, np.ndarray]:
    """(theta_hat (N,), x_hat (N, 3)) with the gateway's calling pattern."""
    n = run.t_s.shape[0]
    th = np.empty(n)
    xs = np.empty((n, 3))
    t, u, y = run.t_s.tolist(), run.u.tolist(), run.y.tolist()
    est.reset(t[0], y[0])
    th[0], xs[0] = est.theta, est.x
    for k in range(1, n):
        est.predict(t[k], u[k - 1])
        est.update(t[k], y[k])
        th[k], xs[k] = est.theta, est.x
    return th, xs


def ise(t_s: np.ndarray, truth: np.ndarray, est: np.ndarray) -> float:
    err2 = (truth - est) ** 2
    return float(np.sum(0.5 * (err2[1:] + err2[:-1]) * np.diff(t_s)))
