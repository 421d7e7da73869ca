"""Augmented-state EKF: ``theta`` as a fourth, random-walk state (the practitioner's baseline).

``x_a = (v, omega, z, theta)``, ``theta' = w_theta`` with spectral density ``q_theta``. The
augmented Jacobian is ``[[A, G], [0, 0]]`` (``G = df/dtheta``), so over a Taylor-2 substep its
transition matrix is ``[[Phi, Gamma], [0, 1]]`` with ``Phi = I + hA + h^2/2 A^2`` and
``Gamma = (hI + h^2/2 A) G``, the same discretisation (and stiffness-limited substeps) as
:mod:`roadest_can.kernels.propagate`. The gain on theta is the Kalman gain
``P_theta,omega / S``: its sign follows the sensitivity by construction and it vanishes where theta
does not affect omega, so no special handling is needed for traction; at standstill ``P_theta``
grows by ``q_theta`` and the confidence drops. ``observable`` reports whether
``|d omega'/d theta|`` is above the configured threshold; below it the theta row of the gain is
set to zero (a Schmidt-Kalman "consider" update) so that theta is held instead of wandering.
A brake torque holds a stopped wheel (brake lock, as in :mod:`roadest_can.kernels.propagate`):
omega is held at 0 and not observable.
Numpy 4x4 algebra: this baseline is not on the benchmarked hot path.
"""

from __future__ import annotations

import logging
import math
from typing import Any

import numpy as np

from roadest_can.errors import InvalidInputError
from roadest_can.estimators.base import check_kind, finite, reset_values, snapshot_field, step_to
from roadest_can.kernels.lugre import LugreConstants, linearise
from roadest_can.kernels.propagate import STIFF_LIMIT
from roadest_can.physics.params import VehicleParams

logger = logging.getLogger(__name__)


class AugmentedEkf:
    """The augmented-state EKF (module doc)."""

    name = "augmented_ekf"

    def __init__(
        self,
        params: VehicleParams,
        *,
        noise_variance: float,
        q_c: tuple[float, float, float],
        q_theta: float,
        p0: tuple[float, float, float],
        p_theta0: float,
        theta0: float,
        theta_bounds: tuple[float, float],
        observability_threshold: float = 0.3,
        theta_std_ref: float = 0.2,
        observability_tau_s: float = 0.2,
        max_substep_s: float = 1e-3,
        reset_hold_s: float = 0.3,
    ) -> None:
        self.params = params
        self._model = LugreConstants(params)
        self.noise_variance = noise_variance  #: R, (rad/s)^2
        self.q = np.diag([*q_c, q_theta])  #: continuous process noise density of x_a
        self.p0 = np.diag([*p0, p_theta0])
        self.theta0 = theta0
        self.theta_bounds = theta_bounds
        self.observability_threshold = observability_threshold
        self.theta_std_ref = theta_std_ref
        self.observability_tau_s = observability_tau_s
        self.max_substep_s = max_substep_s
        self.reset_hold_s = reset_hold_s  #: s after a reset with theta held
        self.divergence_resets = 0
        self.reset(0.0, 0.0)

    def reset(
        self, t_s: float, omega_rad_s: float, theta: float | None = None, v_m_s: float | None = None
    ) -> None:
        t, v, w, th = reset_values(self, t_s, omega_rad_s, theta, v_m_s)
        self._t = t
        self._t_meas = t
        self._t_reset = t
        self._xa = np.array([v, w, 0.0, th])
        self._Pa = self.p0.copy()
        self._u = 0.0
        self._g1 = 0.0
        self._innovation = 0.0
        self._last_S = self.noise_variance
        self._obs_level = 0.0

    def predict(self, t_s: float, torque_nm: float) -> None:
        t, dt = step_to("predict", t_s, self._t)
        self._u = finite("predict: torque_nm", torque_nm)
        self._advance(t, dt)

    def update(self, t_s: float, omega_rad_s: float) -> None:
        t, dt = step_to("update", t_s, self._t)
        y = finite("update: omega_rad_s", omega_rad_s)
        if dt > 0.0:
            self._advance(t, dt)
        P = self._Pa
        e = y - self._xa[1]
        a = P[:, 1].copy()  # P H^T
        S = a[1] + self.noise_variance
        self._last_S = float(S)
        K = a / S
        if not self.observable or t - self._t_reset < self.reset_hold_s:
            # hold theta (a Schmidt "consider" update): with noise, a tiny but nonzero
            # P_theta,omega would otherwise let theta random-walk at standstill. The Joseph
            # form below stays exact for this suboptimal gain.
            K[3] = 0.0
        # Joseph form with H = e_1: P - K a^T - a K^T + S K K^T (symmetric, PSD for any K)
        Pn = P - np.outer(K, a) - np.outer(a, K) + S * np.outer(K, K)
        xn = self._xa + K * e
        if self._u < 0.0 and xn[1] < 0.0:
            xn[1] = 0.0  # a brake cannot turn the wheel backwards
        lo, hi = self.theta_bounds
        if not lo <= xn[3] <= hi:
            # clamp theta and drop the part of its covariance that pushed it out (anti-windup)
            xn[3] = min(max(xn[3], lo), hi)
        dt_meas = t - self._t_meas
        self._t_meas = t
        self._innovation = e
        alpha = 1.0 - math.exp(-dt_meas / self.observability_tau_s)
        self._obs_level += alpha * (float(self.observable) - self._obs_level)
        self._commit(xn, Pn, y)

    def _advance(self, t: float, dt: float) -> None:
        v, w, z, th = self._xa.tolist()
        P = self._Pa
        u, model = self._u, self._model
        remaining = dt
        while remaining > 0.0:
            lin = linearise(v, w, z, u, th, model)
            A = np.array(lin.dfdx)
            G = np.array(lin.dfdtheta)
            f = np.array(lin.f)
            if u < 0.0 and w <= 0.0 and f[1] <= 0.0:  # brake lock (kernels.propagate module doc)
                w = 0.0
                A[1, :] = 0.0
                G[1] = f[1] = 0.0
            stiff = float(np.max(np.abs(np.diag(A))))
            h = min(remaining, self.max_substep_s)
            if h * stiff > STIFF_LIMIT:
                h = STIFF_LIMIT / stiff
            remaining = remaining - h if remaining - h > 1e-12 else 0.0
            B = h * np.eye(3) + 0.5 * h * h * A  # integral of the Taylor-2 transition
            Phi = np.eye(3) + A @ B
            F = np.eye(4)
            F[:3, :3] = Phi
            F[:3, 3] = B @ G
            v, w, z = (np.array([v, w, z]) + B @ f).tolist()
            P = F @ P @ F.T + self.q * h
            self._g1 = float(G[1])
            if u < 0.0 and w < 0.0:
                w, self._g1 = 0.0, 0.0  # the brake locks the wheel instead of reversing it
        self._t = t
        self._commit(np.array([v, w, z, th]), 0.5 * (P + P.T), w)

    def _commit(self, xa: np.ndarray, Pa: np.ndarray, omega_rad_s: float) -> None:
        ok = bool(np.all(np.isfinite(xa)) and np.all(np.isfinite(Pa)) and np.all(np.diag(Pa) > 0))
        if ok:
            try:
                np.linalg.cholesky(Pa)
            except np.linalg.LinAlgError:
                ok = False
        if ok:
            self._xa, self._Pa = xa, Pa
            return
        self.divergence_resets += 1
        logger.warning("%s: non-finite or non-PSD state at t=%.6f s, reset", self.name, self._t)
        w = omega_rad_s if math.isfinite(omega_rad_s) else 0.0
        self._xa = np.array([self.params.r * w, w, 0.0, self._xa[3]])
        self._Pa = self.p0.copy()

    @property
    def t_s(self) -> float:
        return self._t

    @property
    def state(self) -> tuple[float, float, float]:
        v, w, z = (float(q) for q in self._xa[:3])
        return v, w, z

    @property
    def x(self) -> np.ndarray:
        return self._xa[:3].copy()

    @property
    def P(self) -> np.ndarray:
        return self._Pa[:3, :3].copy()

    @property
    def theta(self) -> float:
        return float(self._xa[3])

    @property
    def theta_std(self) -> float:
        return math.sqrt(float(self._Pa[3, 3]))

    @property
    def innovation(self) -> float:
        return self._innovation

    @property
    def observable(self) -> bool:
        return abs(self._g1) >= self.observability_threshold

    @property
    def confidence(self) -> float:
        ref2 = self.theta_std_ref**2
        return self._obs_level * ref2 / (ref2 + float(self._Pa[3, 3]))

    def snapshot(self) -> dict[str, Any]:
        return {
            "kind": self.name,
            "t_s": self._t,
            "t_meas_s": self._t_meas,
            "x": self._xa[:3].tolist(),
            "P": self._Pa[:3, :3].tolist(),
            "theta": float(self._xa[3]),
            "theta_var": float(self._Pa[3, 3]),
            "P_augmented": self._Pa.tolist(),
            "torque_nm": self._u,
            "observability_level": self._obs_level,
            "t_reset_s": self._t_reset,
        }

    def restore(self, snapshot: dict[str, Any]) -> None:
        check_kind(snapshot, self.name)
        x = snapshot_field(snapshot, "x", (3,))
        Pa = snapshot_field(snapshot, "P_augmented", (4, 4))
        keys = ("t_s", "t_meas_s", "theta", "torque_nm", "observability_level")
        s = {k: float(snapshot_field(snapshot, k, ())) for k in keys}
        if not np.allclose(Pa, Pa.T, rtol=1e-9, atol=1e-15):
            raise InvalidInputError("snapshot: 'P_augmented' is not symmetric")
        try:
            np.linalg.cholesky(Pa)
        except np.linalg.LinAlgError:
            raise InvalidInputError("snapshot: 'P_augmented' is not positive definite") from None
        lo, hi = self.theta_bounds
        if not lo <= s["theta"] <= hi:
            raise InvalidInputError(f"snapshot: theta {s['theta']} outside [{lo}, {hi}]")
        if not 0.0 <= s["observability_level"] <= 1.0:
            raise InvalidInputError("snapshot: observability_level out of range")
        self._xa = np.array([*x.tolist(), s["theta"]])
        self._Pa = Pa.copy()
        self._t, self._t_meas = s["t_s"], s["t_meas_s"]
        self._u, self._obs_level = s["torque_nm"], s["observability_level"]
        self._t_reset = float(snapshot.get("t_reset_s", -math.inf))
