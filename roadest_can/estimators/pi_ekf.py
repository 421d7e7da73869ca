"""PI-EKF of Matusko, Petrovic & Peric (2003), eq. (12)-(19), with a sign-correct integral term.

EKF on ``x = (v, omega, z)`` with ``theta`` a known parameter of ``f`` and ``h(x) = omega``
(``H = [0, 1, 0]``), discretised as in :mod:`roadest_can.kernels.propagate`. The measurement
update (12)-(14) has a scalar innovation variance ``S = P11 + R``, so there is no matrix inverse;
the covariance update is the Joseph form (symmetric and PSD for any gain, eq. (14) is not).

The integral term (19) is ``theta += K_I * (dt/1 ms) * d * e`` with ``e = y - omega_prior`` and
``dt`` the time since the previous measurement (``K_I`` is per the paper's 1 ms sample, so the
same value works at 100 Hz and 1 kHz), and the direction ``d``:

* ``sensitivity="paper"``: ``d = paper_sign`` (fixed, eq. (19) literally with ``K_I*paper_sign``).
  In this model a larger theta (slipperier road) *lowers* omega under braking, so the paper's
  braking experiments need ``paper_sign = -1``; the same fixed sign diverges under traction.
* ``sensitivity="signed"`` (default): ``d = s / (|s| + sensitivity_knee)`` with
  ``s = d omega'/d theta`` at the prior (rate independent, rad/s^2 per unit theta). Its sign
  follows the slip (negative braking, positive traction) and it fades out as the slip goes to 0.
  (The propagated sensitivity ``psi = H dx/dtheta`` is kept for the variance recursion but not used
  for the sign: its v component remembers a whole braking phase and flips sign when the brake is
  released, which drove theta the wrong way.) When the instantaneous sensitivity
  ``|d omega'/d theta|`` is below ``observability_threshold`` (near-zero slip, standstill), theta
  is held, ``observable`` is False and the confidence decays. Theta is also held for
  ``reset_hold_s`` after a reset, while ``v = r*omega`` is still a guess (a wrong initial slip
  would otherwise move theta).

``theta`` is clamped to ``theta_bounds`` (clamping the integrator is its anti-windup). Its variance
follows the recursion of the fixed-gain scalar filter: ``p += q_theta*dt`` between measurements,
``p = (1 - k psi)^2 p + k^2 S`` at each update with the gain ``k = K_I (dt/1 ms) d`` actually used.

**Start-up: theta in the covariance during the reset hold.** ``P`` is the covariance of ``x``
*given* theta (theta is a known parameter of ``f``). Right after a reset that is overconfident:
``v = r*omega`` is a guess (variance ``p0[0]``) and the only thing that makes ``omega`` depend on
``v`` is the tyre force, a small difference of two large bristle terms (``sigma1*v_r`` against
``(sigma0 - sigma1*c)*z``, about 69 against 65 N per m/s). With a small R the first updates trust
the linearisation at the guessed slip; the ``v``-``omega`` correlation can come out with the wrong
sign and walk ``v`` into a false sliding state (``v`` 5-12 m/s low, friction saturated, so
``omega`` no longer tells ``v``), where ``P`` has already collapsed. With theta exactly known the
augmented EKF does the same. What keeps the augmented EKF out of it is theta's variance in its
covariance: a state with large slip is one where theta matters, so it is uncertain there. So until
``reset_hold_s`` after a reset the filter carries the joint covariance of ``(x, theta)``
(a Schmidt "consider" filter: theta keeps the gain of eq. (19), propagated as in
:func:`~roadest_can.kernels.propagate.propagate_augmented`, Joseph update with the full
gain). At the end of the hold it conditions on theta: ``P <- P_xx - c c^T / p_theta`` (the Schur
complement, the covariance given theta) and ``psi``'s sensitivity ``W <- c / p_theta`` (the
regression of ``x`` on theta), and goes on as above. After the hold theta is left out of the
state covariance again on purpose: there the integral term needs the innovation, and a filter that
explains theta's error by moving ``x`` would take it away (measured: theta's ISE about doubles).
"""

from __future__ import annotations

import logging
import math
from typing import Any

import numpy as np

from roadest_can.errors import InvalidInputError
from roadest_can.estimators.base import (
    all_finite,
    check_kind,
    reset_values,
    snapshot_field,
    step_inputs,
)
from roadest_can.estimators.innovation import InnovationGate
from roadest_can.estimators.wheel_ekf import WheelSpeedEkf
from roadest_can.kernels.covariance import (
    is_covariance,
    is_covariance4,
    joseph_omega_update3,
    joseph_omega_update4,
    sym_to_rows,
)
from roadest_can.kernels.lugre import LugreConstants
from roadest_can.kernels.propagate import (
    Sym3,
    Sym4,
    Vec3,
    propagate,
    propagate_augmented,
)
from roadest_can.physics.params import VehicleParams

logger = logging.getLogger(__name__)

PAPER_SAMPLE_S = 1e-3  #: K_I is defined per this sample period (the paper's 1 kHz)


class PiEkf(WheelSpeedEkf):
    """The PI-EKF (module doc); built by :func:`roadest_can.estimators.config.make_estimator`."""

    name = "pi_ekf"

    def __init__(
        self,
        params: VehicleParams,
        *,
        noise_variance: float,
        k_i: float,
        q_c: tuple[float, float, float],
        p0: tuple[float, float, float],
        theta0: float,
        theta_bounds: tuple[float, float],
        sensitivity: str = "signed",
        paper_sign: float = -1.0,
        sensitivity_knee: float = 10.0,
        observability_threshold: float = 0.3,
        q_theta: float = 0.05,
        theta_std_ref: float = 0.2,
        observability_tau_s: float = 0.2,
        max_substep_s: float = 1e-3,
        reset_hold_s: float = 0.3,
        gate_nis: float = math.inf,
        gate_max_s: float = 0.05,
    ) -> None:
        self.params = params
        self._model = LugreConstants(params)  # the LuGre model's constants, bound once
        self.noise_variance = noise_variance  #: R, (rad/s)^2
        #: chi-square gate of the wheel-speed innovation (:mod:`~roadest_can.estimators.innovation`)
        self.gate = InnovationGate(gate_nis, gate_max_s)
        self.k_i = k_i  #: integral gain per 1 ms sample, theta per rad/s
        self.q_c = q_c  #: continuous process noise density (v, omega, z)
        self.p0 = p0  #: initial variances (v, omega, z)
        self.theta0 = theta0
        self.theta_bounds = theta_bounds
        self.sensitivity = sensitivity
        self.paper_sign = paper_sign
        self.sensitivity_knee = (
            sensitivity_knee  #: rad/s^2 per theta: |d omega'/d theta| at d = 1/2
        )
        self.observability_threshold = observability_threshold  #: rad/s^2 per unit theta
        self.q_theta = q_theta  #: 1/s, random-walk density of theta in its variance recursion
        self.theta_std_ref = theta_std_ref
        self.observability_tau_s = observability_tau_s
        self.max_substep_s = max_substep_s
        self.reset_hold_s = (
            reset_hold_s  #: s after a reset with theta held (v = r*omega is a guess)
        )
        self.divergence_resets = 0  #: times the filter had to reset a non-finite / non-PSD state
        self.reset(0.0, 0.0)

    # -- interface ---------------------------------------------------------------------------
    def reset(
        self, t_s: float, omega_rad_s: float, theta: float | None = None, v_m_s: float | None = None
    ) -> None:
        t, v, w, th = reset_values(self, t_s, omega_rad_s, theta, v_m_s)
        lo, hi = self.theta_bounds
        self._start(t, (v, w, 0.0), th, self.p0[1] + self.noise_variance)
        self._P: Sym3 = (self.p0[0], 0.0, 0.0, self.p0[1], 0.0, self.p0[2])
        self._P_prior: Sym3 = self._P
        self._W = (0.0, 0.0, 0.0)  # d x / d theta
        self._G = (0.0, 0.0, 0.0)  # d f / d theta at the current estimate
        self._theta_var = (0.5 * (hi - lo)) ** 2
        # the reset hold (module doc): while it lasts P is joint with theta, through cov(x, theta)
        self._holding = self.reset_hold_s > 0
        self._c: Vec3 = (0.0, 0.0, 0.0)  # cov(x, theta) while holding; zeros after it

    def update(self, t_s: float, omega_rad_s: float) -> None:
        t, dt, y = step_inputs("update", t_s, self._t, "omega_rad_s", omega_rad_s)
        if dt > 0.0:
            self._advance(t, dt)
        if self._holding:
            self._end_hold()
        if self._holding:  # not nested: _end_hold may have ended it
            self._update_joint(t, y)
            return
        v, w, z = self._x
        _, p01, _, p11, p12, _ = self._P
        s0, s1, s2 = self._W
        e = y - w
        S = p11 + self.noise_variance
        self._P_prior = self._P
        if not self._admit(t, e, S):
            return
        k0, k1, k2 = p01 / S, p11 / S, p12 / S
        # Joseph form (I-KH)P(I-KH)^T + K R K^T with H = [0,1,0]: symmetric and PSD
        P = joseph_omega_update3(self._P, S, (k0, k1, k2))
        w_post = w + k1 * e
        if self._u < 0.0 and w_post < 0.0:
            w_post = 0.0  # a brake cannot turn the wheel backwards (kernels.propagate: brake lock)
        x = (v + k0 * e, w_post, z + k2 * e)
        psi = s1  # d omega_prior / d theta
        gain = self._integral_gain(t)
        lo, hi = self.theta_bounds
        theta = self._theta + gain * e  # min(max(., lo), hi), without the builtin calls
        if lo > theta:
            theta = lo
        if hi < theta:
            theta = hi
        var = (1.0 - gain * psi) ** 2 * self._theta_var + gain * gain * S
        cap = (hi - lo) ** 2
        self._theta_var = cap if cap < var else var
        # sensitivity of the posterior: the correction K e also depends on theta through e
        W = (s0 - k0 * psi, s1 - k1 * psi, s2 - k2 * psi)
        self._after_update(t, e)
        if not (is_covariance(P) and all_finite(x + W) and math.isfinite(theta)):
            self._diverged(y)
            return
        self._x, self._P, self._W, self._theta = x, P, W, theta

    # -- internals ---------------------------------------------------------------------------
    def _integral_gain(self, t: float) -> float:
        """``K_I (dt/1 ms) d`` of eq. (19) for a measurement at ``t``; sets ``observable``."""
        scale = self.k_i * (t - self._t_meas) / PAPER_SAMPLE_S
        strength = abs(self._G[1])  # |d omega'/d theta|, rad/s^2 per unit theta
        if self.sensitivity == "paper":
            self._observable = True
            return scale * self.paper_sign
        settled = t - self._t_reset >= self.reset_hold_s
        self._observable = settled and strength >= self.observability_threshold
        if not self._observable:
            return 0.0
        return scale * self._G[1] / (strength + self.sensitivity_knee)

    def _update_joint(self, t: float, y: float) -> None:
        """The measurement update on the joint covariance of ``(x, theta)`` (reset hold)."""
        v, w, z = self._x
        P_prior = self._joint()
        p01, p11, p12 = P_prior[1], P_prior[4], P_prior[5]
        e = y - w
        S = p11 + self.noise_variance
        self._P_prior = self._P
        if not self._admit(t, e, S):
            return
        k0, k1, k2 = p01 / S, p11 / S, p12 / S
        k3 = self._integral_gain(t)  # theta keeps its own gain (a consider update)
        # Joseph form with H = e_1, for any gain
        P: Sym4 = joseph_omega_update4(P_prior, S, (k0, k1, k2, k3))
        w_post = w + k1 * e
        if self._u < 0.0 and w_post < 0.0:
            w_post = 0.0  # a brake cannot turn the wheel backwards (kernels.propagate: brake lock)
        x = (v + k0 * e, w_post, z + k2 * e)
        lo, hi = self.theta_bounds
        theta = min(max(self._theta + k3 * e, lo), hi)
        self._after_update(t, e)
        if not (is_covariance4(P) and all_finite(x) and math.isfinite(theta)):
            self._diverged(y)
            return
        self._x, self._theta = x, theta
        self._set_joint(P)

    def _set_joint(self, P: Sym4) -> None:
        """Store the joint covariance; theta's variance capped at ``(hi - lo)^2`` (stays PSD)."""
        cap = (self.theta_bounds[1] - self.theta_bounds[0]) ** 2
        if P[9] > cap:  # scale theta's row and column: a congruence, so still PSD
            f = math.sqrt(cap / P[9])
            P = (P[0], P[1], P[2], f * P[3], P[4], P[5], f * P[6], P[7], f * P[8], cap)
        self._P = (P[0], P[1], P[2], P[4], P[5], P[7])
        self._c = (P[3], P[6], P[8])
        self._theta_var = P[9]

    def _joint(self) -> Sym4:
        """The joint covariance of ``(x, theta)`` from ``P``, ``c`` and theta's variance."""
        p00, p01, p02, p11, p12, p22 = self._P
        c0, c1, c2 = self._c
        return (p00, p01, p02, c0, p11, p12, c1, p22, c2, self._theta_var)

    def _end_hold(self) -> None:
        """At the end of the reset hold: condition the joint covariance on theta (module doc)."""
        if not self._holding or self._t - self._t_reset < self.reset_hold_s:
            return
        p00, p01, p02, c0, p11, p12, c1, p22, c2, p33 = self._joint()
        self._holding = False
        self._c = (0.0, 0.0, 0.0)
        self._W = (c0 / p33, c1 / p33, c2 / p33)
        self._P = (
            p00 - c0 * c0 / p33,
            p01 - c0 * c1 / p33,
            p02 - c0 * c2 / p33,
            p11 - c1 * c1 / p33,
            p12 - c1 * c2 / p33,
            p22 - c2 * c2 / p33,
        )
        self._theta_var = p33

    def _advance(self, t: float, dt: float) -> None:
        if self._holding:
            self._end_hold()
        if self._holding:
            x, P4, g1 = propagate_augmented(
                self._x,
                self._joint(),
                self._u,
                self._theta,
                dt,
                self.q_c,
                self.q_theta,
                self._model,
                self.max_substep_s,
            )
            self._t = t
            if not (is_covariance4(P4) and all_finite(x)):
                self._diverged(self._x[1])
                return
            self._x, self._G = x, (0.0, g1, 0.0)
            self._set_joint(P4)
            return
        x, P, W, G = propagate(
            self._x,
            self._P,
            self._W,
            self._u,
            self._theta,
            dt,
            self.q_c,
            self._model,
            self.max_substep_s,
        )
        self._t = t
        lo, hi = self.theta_bounds
        var = self._theta_var + self.q_theta * dt
        cap = (hi - lo) ** 2
        self._theta_var = cap if cap < var else var  # min(var, cap), without the builtin call
        if not (is_covariance(P) and all_finite(x + W)):
            self._diverged(self._x[1])
            return
        self._x, self._P, self._W, self._G = x, P, W, G

    def _diverged(self, omega_rad_s: float) -> None:
        """Reset state and covariance to a sane prior around the measurement; keep theta."""
        self.divergence_resets += 1
        logger.warning(
            "%s: non-finite or non-PSD state at t=%.6f s, reset #%d",
            self.name,
            self._t,
            self.divergence_resets,
        )
        w = omega_rad_s if math.isfinite(omega_rad_s) else 0.0
        self._x = (self.params.r * w, w, 0.0)
        self._P = (self.p0[0], 0.0, 0.0, self.p0[1], 0.0, self.p0[2])
        self._W = (0.0, 0.0, 0.0)
        self._c = (0.0, 0.0, 0.0)  # a hold in progress goes on, from an uncorrelated state

    # -- read-only view ----------------------------------------------------------------------
    @property
    def in_reset_hold(self) -> bool:
        """True during the reset hold, while P is joint with theta (module doc)."""
        return self._holding

    def _theta_variance(self) -> float:
        return self._theta_var

    def _state_covariance(self, prior: bool) -> list[list[float]]:
        """During the reset hold ``P`` is the covariance given theta of the joint one."""
        return sym_to_rows(self._P_prior if prior else self._P)

    def snapshot(self) -> dict[str, Any]:
        """The state; during the reset hold also ``cov_x_theta`` (``P`` is joint with theta)."""
        snap: dict[str, Any] = {
            "kind": self.name,
            "t_s": self._t,
            "t_meas_s": self._t_meas,
            "x": list(self._x),
            "P": sym_to_rows(self._P),
            "theta": self._theta,
            "theta_var": self._theta_var,
            "sensitivity_dx_dtheta": list(self._W),
            "torque_nm": self._u,
            "observability_level": self._obs_level,
            "t_reset_s": self._t_reset,
        }
        if self._holding:
            snap["cov_x_theta"] = list(self._c)
        return snap

    def restore(self, snapshot: dict[str, Any]) -> None:
        check_kind(snapshot, self.name)
        x = snapshot_field(snapshot, "x", (3,))
        P = snapshot_field(snapshot, "P", (3, 3))
        W = snapshot_field(snapshot, "sensitivity_dx_dtheta", (3,))
        scalars = {
            k: float(snapshot_field(snapshot, k, ()))
            for k in ("t_s", "t_meas_s", "theta", "theta_var", "torque_nm", "observability_level")
        }
        if not np.allclose(P, P.T, rtol=1e-9, atol=1e-15):
            raise InvalidInputError("snapshot: 'P' is not symmetric")
        sym: Sym3 = (
            float(P[0, 0]),
            float(P[0, 1]),
            float(P[0, 2]),
            float(P[1, 1]),
            float(P[1, 2]),
            float(P[2, 2]),
        )
        if not is_covariance(sym):
            raise InvalidInputError("snapshot: 'P' is not positive definite")
        lo, hi = self.theta_bounds
        if not lo <= scalars["theta"] <= hi:
            raise InvalidInputError(f"snapshot: theta {scalars['theta']} outside [{lo}, {hi}]")
        if scalars["theta_var"] < 0 or not 0.0 <= scalars["observability_level"] <= 1.0:
            raise InvalidInputError("snapshot: theta_var or observability_level out of range")
        c: Vec3 = (0.0, 0.0, 0.0)
        holding = "cov_x_theta" in snapshot  # joint with theta: taken during the reset hold
        if holding:
            c0, c1, c2 = (float(q) for q in snapshot_field(snapshot, "cov_x_theta", (3,)))
            c = (c0, c1, c2)
            p00, p01, p02, p11, p12, p22 = sym
            if not is_covariance4((p00, p01, p02, c0, p11, p12, c1, p22, c2, scalars["theta_var"])):
                raise InvalidInputError("snapshot: 'P' with 'cov_x_theta' is not positive definite")
        self._x = tuple(float(q) for q in x)  # type: ignore[assignment]
        self._P = sym
        self._W = tuple(float(q) for q in W)  # type: ignore[assignment]
        self._t, self._t_meas = scalars["t_s"], scalars["t_meas_s"]
        self._theta, self._theta_var = scalars["theta"], scalars["theta_var"]
        self._u, self._obs_level = scalars["torque_nm"], scalars["observability_level"]
        self._G = (0.0, 0.0, 0.0)
        self._observable = False
        self._t_reset = float(snapshot.get("t_reset_s", -math.inf))
        self._holding, self._c = holding, c
