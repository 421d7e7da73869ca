"""Adaptive passivity-based observer, the paper's baseline (a reconstruction of its ref. [1]).

Canudas de Wit & Horowitz (CDC 1999) is not available here; this observer is re-derived from a
Lyapunov/passivity argument in ``docs/passivity_observer.md``. It uses only the measured wheel
speed ``omega`` and the torque ``u``, and estimates ``v``, ``z`` and ``theta``:

    omega_hat' = (u - r F_hat - sigma_omega omega_hat)/J + l_omega * e
    v_hat'     = F_hat/m + l_v * e
    z_hat'     = vr_hat - (theta_hat a_hat + beta) z_hat + l_z * e
    theta_hat' = gamma * phi * e,        phi = d omega'/d theta = r Fn sigma1 a_hat z_hat / J

with ``e = omega - omega_hat``, ``a = sigma0 |v_r| / g(v_r)``, ``beta = kappa r |omega| / L`` and
``F_hat`` the LuGre force of the estimates. ``phi`` carries the sign of ``z`` (of the slip), so the
adaptation has the right sign under braking and traction and stops at zero slip (``phi -> 0``);
below ``observability_threshold`` it is switched off altogether (theta held). Between samples the
measurement is held (ZOH) and the observer ODE is integrated with RK4 in substeps of at most
``max_substep_s`` (and ``h * c <= 1`` for the stiff bristle mode), so it is rate independent.
A brake torque holds a stopped wheel: while ``u < 0`` and ``omega_hat <= 0`` with ``omega_hat'``
not positive, ``omega_hat`` is held at 0 and ``phi = 0`` (theta held, not observable). There is no
covariance: ``P`` is reported as zeros and ``theta_std`` from a windowed statistic of
the adaptation (the RMS of ``theta_hat`` about its running mean, time constant ``stat_tau_s``).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from roadest_can.errors import InvalidInputError
from roadest_can.estimators.base import check_kind, finite, reset_values, snapshot_field, step_to
from roadest_can.physics.params import VehicleParams


class PassivityObserver:
    """The reconstructed adaptive observer (module doc)."""

    name = "passivity"

    def __init__(
        self,
        params: VehicleParams,
        *,
        l_omega: float,
        l_v: float,
        l_z: float,
        gamma: float,
        theta0: float,
        theta_bounds: tuple[float, float],
        observability_threshold: float = 0.3,
        theta_std_ref: float = 0.2,
        stat_tau_s: float = 0.5,
        max_substep_s: float = 1e-3,
        reset_hold_s: float = 0.3,
    ) -> None:
        self.params = params
        self.l_omega = l_omega  #: 1/s, output injection into omega_hat
        self.l_v = l_v  #: m/s per rad/s per s, output injection into v_hat
        self.l_z = l_z  #: m per rad/s per s, output injection into z_hat
        self.gamma = gamma  #: adaptation gain, theta per (rad/s^2 * rad/s * s)
        self.theta0 = theta0
        self.theta_bounds = theta_bounds
        self.observability_threshold = observability_threshold
        self.theta_std_ref = theta_std_ref
        self.stat_tau_s = stat_tau_s
        self.max_substep_s = max_substep_s
        self.reset_hold_s = reset_hold_s  #: s after a reset with theta held
        self.reset(0.0, 0.0)

    def reset(
        self, t_s: float, omega_rad_s: float, theta: float | None = None, v_m_s: float | None = None
    ) -> None:
        t, v, w, th = reset_values(self, t_s, omega_rad_s, theta, v_m_s)
        lo, hi = self.theta_bounds
        self._t = t
        self._t_reset = t
        self._s = (v, w, 0.0, th)  # v, omega, z, theta
        self._y = w
        self._u = 0.0
        self._innovation = 0.0
        self._phi = 0.0
        self._mean = self._s[3]
        self._var = (0.5 * (hi - lo)) ** 2
        self._obs_level = 0.0
        self._settled = False

    def _rhs(self, s: tuple[float, float, float, float], y: float) -> tuple[float, ...]:
        p = self.params
        v, w, z, th = s
        vr = p.r * w - v
        a_abs = math.sqrt(vr * vr + p.abs_eps_m_s * p.abs_eps_m_s)
        g = p.mu_c + (p.mu_s - p.mu_c) * math.exp(-math.sqrt(a_abs / p.v_s))
        a = p.sigma0 * a_abs / g
        beta = p.kappa * p.r * math.sqrt(y * y + p.abs_eps_rad_s * p.abs_eps_rad_s) / p.L
        zdot = vr - (th * a + beta) * z
        bristle = p.Fn * (p.sigma0 * z + p.sigma1 * zdot)
        force = bristle + p.Fn * p.sigma2 * vr
        wheel_force = force if p.sigma2_in_wheel_row else bristle  # eq. (7) by default
        e = y - w
        phi = p.r * p.Fn * p.sigma1 * a * z / p.J
        wdot = (self._u - p.r * wheel_force - p.sigma_omega * w) / p.J + self.l_omega * e
        if self._u < 0.0 and w <= 0.0 and wdot <= 0.0:
            wdot = phi = 0.0  # brake lock: omega held at 0, theta has no effect on it
        self._phi = phi
        adapt = abs(phi) >= self.observability_threshold and self._settled
        dth = self.gamma * phi * e if adapt else 0.0
        return (force / p.m + self.l_v * e, wdot, zdot + self.l_z * e, dth, th * a + beta)

    def _advance(self, t: float, dt: float) -> None:
        s, y = self._s, self._y
        self._settled = t - self._t_reset >= self.reset_hold_s
        remaining = dt
        lo, hi = self.theta_bounds
        while remaining > 0.0:
            k1 = self._rhs(s, y)
            stiff = max(k1[4], self.l_omega)
            h = min(remaining, self.max_substep_s, 1.0 / stiff if stiff > 0 else remaining)
            remaining = remaining - h if remaining - h > 1e-12 else 0.0
            s2 = tuple(a + 0.5 * h * b for a, b in zip(s, k1[:4], strict=True))
            k2 = self._rhs(s2, y)  # type: ignore[arg-type]
            s3 = tuple(a + 0.5 * h * b for a, b in zip(s, k2[:4], strict=True))
            k3 = self._rhs(s3, y)  # type: ignore[arg-type]
            s4 = tuple(a + h * b for a, b in zip(s, k3[:4], strict=True))
            k4 = self._rhs(s4, y)  # type: ignore[arg-type]
            s = tuple(
                a + h / 6.0 * (b + 2.0 * c + 2.0 * d + e)
                for a, b, c, d, e in zip(s, k1[:4], k2[:4], k3[:4], k4[:4], strict=True)
            )  # type: ignore[assignment]
            w_new = 0.0 if self._u < 0.0 and s[1] < 0.0 else s[1]  # a brake does not reverse
            s = (s[0], w_new, s[2], min(max(s[3], lo), hi))
        if all(math.isfinite(q) for q in s):
            self._s = s
        else:  # cannot happen with bounded gains; keep the last good state rather than NaN
            raise InvalidInputError(f"{self.name}: observer state became non-finite at t={t}")
        self._t = t
        self._rhs(self._s, y)  # refresh phi at the new state
        alpha = 1.0 - math.exp(-dt / self.stat_tau_s) if dt > 0 else 0.0
        d = self._s[3] - self._mean
        self._mean += alpha * d
        self._var = (1.0 - alpha) * (self._var + alpha * d * d)
        self._obs_level += alpha * (float(self.observable) - self._obs_level)

    def predict(self, t_s: float, torque_nm: float) -> None:
        t, dt = step_to("predict", t_s, self._t)
        self._u = finite("predict: torque_nm", torque_nm)
        self._advance(t, dt)

    def update(self, t_s: float, omega_rad_s: float) -> None:
        t, dt = step_to("update", t_s, self._t)
        y = finite("update: omega_rad_s", omega_rad_s)
        if dt > 0.0:
            self._advance(t, dt)
        self._innovation = y - self._s[1]
        self._y = y  # held until the next measurement

    @property
    def t_s(self) -> float:
        return self._t

    @property
    def state(self) -> tuple[float, float, float]:
        return self._s[0], self._s[1], self._s[2]

    @property
    def x(self) -> np.ndarray:
        return np.array(self._s[:3])

    @property
    def P(self) -> np.ndarray:
        return np.zeros((3, 3))

    @property
    def theta(self) -> float:
        return self._s[3]

    @property
    def theta_std(self) -> float:
        return math.sqrt(self._var)

    @property
    def innovation(self) -> float:
        return self._innovation

    @property
    def observable(self) -> bool:
        return self._settled and abs(self._phi) >= self.observability_threshold

    @property
    def confidence(self) -> float:
        ref2 = self.theta_std_ref**2
        return self._obs_level * ref2 / (ref2 + self._var)

    def snapshot(self) -> dict[str, Any]:
        return {
            "kind": self.name,
            "t_s": self._t,
            "x": list(self._s[:3]),
            "P": np.zeros((3, 3)).tolist(),
            "theta": self._s[3],
            "theta_var": self._var,
            "theta_mean": self._mean,
            "omega_meas_rad_s": self._y,
            "torque_nm": self._u,
            "observability_level": self._obs_level,
            "t_reset_s": self._t_reset,
        }

    def restore(self, snapshot: dict[str, Any]) -> None:
        check_kind(snapshot, self.name)
        x = snapshot_field(snapshot, "x", (3,))
        keys = ("t_s", "theta", "theta_var", "theta_mean", "omega_meas_rad_s", "torque_nm")
        s = {k: float(snapshot_field(snapshot, k, ())) for k in keys + ("observability_level",)}
        lo, hi = self.theta_bounds
        if not lo <= s["theta"] <= hi:
            raise InvalidInputError(f"snapshot: theta {s['theta']} outside [{lo}, {hi}]")
        if s["theta_var"] < 0 or not 0.0 <= s["observability_level"] <= 1.0:
            raise InvalidInputError("snapshot: theta_var or observability_level out of range")
        self._s = (float(x[0]), float(x[1]), float(x[2]), s["theta"])
        self._t, self._var, self._mean = s["t_s"], s["theta_var"], s["theta_mean"]
        self._y, self._u = s["omega_meas_rad_s"], s["torque_nm"]
        self._obs_level = s["observability_level"]
        self._t_reset = float(snapshot.get("t_reset_s", -math.inf))
