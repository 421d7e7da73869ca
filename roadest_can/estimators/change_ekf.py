"""Beyond the paper: augmented EKF with a CUSUM road-change detector and a measured noise level.

State ``(v, omega, z, theta)`` with theta a random walk of small density ``q_theta`` (smooth and
quiet while the road stays the same), propagated with
:func:`roadest_can.kernels.propagate.propagate_augmented` (plain floats, the hot path). The
theta gain is the Kalman gain ``P_theta,omega / S``: its sign follows the slip by construction, it
accounts for the measurement rate and for the noise (fewer or noisier samples, smaller gain), and
it vanishes where theta does not act on omega.

**Road changes** are abrupt, which a random walk models badly. A two-sided CUSUM on the normalised
innovation ``nu = e/sqrt(S)`` (N(0, 1) while the filter is consistent) detects a persistent bias:
``g+ = max(0, g+ + nu - k)``, ``g- = max(0, g- - nu - k)``; when either exceeds ``h`` the theta
variance is raised by ``jump_variance`` (covariance resetting: the filter "forgets" theta and
re-learns it at the rate the data allow) and both sums restart. ``k``, ``h`` are per measurement,
so at a lower rate a change takes longer (in seconds) to be confirmed: there is less information.
The CUSUM runs only while theta is observable. ``h`` = 20 at ``k`` = 0.35 puts the false-alarm
interval near 10^7 samples (Siegmund); a false alarm is costly where the data are poor (near
standstill theta cannot be re-learnt), a late true alarm costs little (the random walk follows).

**Unidentifiable theta.** In steady braking without excitation v and theta explain the same slip;
a random walk would grow theta's variance without bound there and the noise would drag theta
along that direction. The random walk therefore pauses while ``P_theta`` is above a cap:
``p_theta_max`` at the noise density R*dt = 0.1 (rad/s)^2 * 1 ms, scaled by ``sqrt(R*dt / that)``
(the steady variance of a random walk seen through white noise goes as the square root of the noise
density: at 100 Hz the cap is sqrt(10) times larger).

**Noise level.** ``R`` is the configured variance at the start; with ``noise_window_s > 0`` it is
re-estimated by covariance matching, ``E[e^2] = P_omega,prior + R``: the exponentially weighted
mean of ``e^2 - P_omega,prior`` over ``noise_window_s`` (weight ``1 - exp(-dt/window)`` per
measurement), kept within ``noise_ratio_bounds`` of the configured value. A wrong configured R then
corrects itself, and with it the theta gain.

Unobservable (``|d omega'/d theta| < observability_threshold``, the first ``reset_hold_s`` after a
reset, or the brake holding a stopped wheel): the theta row of the gain is zero (a Schmidt
"consider" update; the Joseph form is exact for it), so theta is held and ``observable`` is False.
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
    is_covariance4,
    joseph_omega_update4,
    sym4_to_rows,
)
from roadest_can.kernels.lugre import LugreConstants
from roadest_can.kernels.propagate import (
    Sym4,
    propagate_augmented,
)
from roadest_can.physics.params import VehicleParams

logger = logging.getLogger(__name__)

#: ``p_theta_max`` is given for this noise density: R = 0.1 (rad/s)^2 per 1 ms sample
REF_NOISE_VARIANCE = 0.1
REF_SAMPLE_S = 1e-3


class ChangeEkf(WheelSpeedEkf):
    """Augmented EKF with CUSUM change detection and innovation-based R (module doc)."""

    name = "change_ekf"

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
        cusum_drift: float = 0.35,
        cusum_threshold: float = 20.0,
        jump_variance: float = 0.3,
        p_theta_max: float = 0.003,
        noise_window_s: float = 2.0,
        noise_ratio_bounds: tuple[float, float] = (0.01, 100.0),
        observability_threshold: float = 0.5,
        theta_std_ref: float = 0.2,
        observability_tau_s: float = 0.2,
        max_substep_s: float = 1e-3,
        reset_hold_s: float = 0.3,
        gate_nis: float = math.inf,
        gate_max_s: float = 0.05,
    ) -> None:
        self.params = params
        self._model = LugreConstants(params)  # the LuGre model's constants, bound once
        self.noise_variance = noise_variance  #: configured R, (rad/s)^2 (initial value)
        #: chi-square gate of the wheel-speed innovation (:mod:`~roadest_can.estimators.innovation`)
        self.gate = InnovationGate(gate_nis, gate_max_s)
        self.q_c = q_c  #: continuous process noise density (v, omega, z)
        self.q_theta = q_theta  #: 1/s, random-walk density of theta between changes
        self.p0 = p0  #: initial variances (v, omega, z)
        self.p_theta0 = p_theta0  #: initial theta variance
        self.theta0 = theta0
        self.theta_bounds = theta_bounds
        self.cusum_drift = cusum_drift  #: k, per measurement, in units of the innovation's std
        self.cusum_threshold = cusum_threshold  #: h, alarm level of the CUSUM sums
        self.jump_variance = jump_variance  #: theta variance added when a change is detected
        self.p_theta_max = p_theta_max  #: theta variance beyond which the random walk pauses
        self.noise_window_s = noise_window_s  #: s, averaging of the R estimate (0: R fixed)
        self.noise_ratio_bounds = noise_ratio_bounds  #: R estimate / configured R stays within
        self.observability_threshold = observability_threshold  #: rad/s^2 per unit theta
        self.theta_std_ref = theta_std_ref
        self.observability_tau_s = observability_tau_s
        self.max_substep_s = max_substep_s
        self.reset_hold_s = reset_hold_s
        self.divergence_resets = 0  #: times a non-finite / non-PD state had to be reset
        self.changes_detected = 0  #: CUSUM alarms since construction
        self.reset(0.0, 0.0)

    # -- interface ---------------------------------------------------------------------------
    def reset(
        self, t_s: float, omega_rad_s: float, theta: float | None = None, v_m_s: float | None = None
    ) -> None:
        t, v, w, th = reset_values(self, t_s, omega_rad_s, theta, v_m_s)
        self._r = self.noise_variance  #: (rad/s)^2, the R in use
        self._start(t, (v, w, 0.0), th, self.p0[1] + self._r)
        self._P = self._prior_covariance(self.p_theta0)
        self._P_prior = self._P
        self._g1 = 0.0
        self._cusum_pos = 0.0
        self._cusum_neg = 0.0
        self._p_theta_cap = self.p_theta_max

    def update(self, t_s: float, omega_rad_s: float) -> None:
        t, dt, y = step_inputs("update", t_s, self._t, "omega_rad_s", omega_rad_s)
        if dt > 0.0:
            self._advance(t, dt)
        v, w, z = self._x
        P_prior = self._P
        p01, p11, p12, p13 = P_prior[1], P_prior[4], P_prior[5], P_prior[6]
        e = y - w
        S = p11 + self._r
        self._P_prior = P_prior
        if not self._admit(t, e, S):  # chi-square gate: the filter stays at its prior
            return
        settled = t - self._t_reset >= self.reset_hold_s
        observable = settled and abs(self._g1) >= self.observability_threshold
        # gain K = P H^T / S with H = e_omega; theta row zeroed when unobservable (consider update)
        k0, k1, k2 = p01 / S, p11 / S, p12 / S
        k3 = p13 / S if observable else 0.0
        # Joseph form (symmetric, PSD for any K)
        P: Sym4 = joseph_omega_update4(P_prior, S, (k0, k1, k2, k3))
        w_post = w + k1 * e
        if self._u < 0.0 and w_post < 0.0:
            w_post = 0.0  # a brake cannot turn the wheel backwards
        x = (v + k0 * e, w_post, z + k2 * e)
        lo, hi = self.theta_bounds
        theta = self._theta + k3 * e  # clamping is the anti-windup: min(max(., lo), hi)
        if lo > theta:
            theta = lo
        if hi < theta:
            theta = hi
        dt_meas = t - self._t_meas
        self._observable = observable
        self._after_update(t, e)
        if not (is_covariance4(P) and all_finite(x) and math.isfinite(theta)):
            self._diverged(y)
            return
        self._x, self._theta = x, theta
        self._P = P
        self._adapt_noise(e, p11, dt_meas)
        if dt_meas > 0.0:
            # a random walk's steady theta variance goes as sqrt(noise density R*dt): scale the cap
            density = self._r * dt_meas / (REF_NOISE_VARIANCE * REF_SAMPLE_S)
            self._p_theta_cap = self.p_theta_max * math.sqrt(density)
        if observable:
            self._detect_change(e / math.sqrt(S))

    # -- internals ---------------------------------------------------------------------------
    def _prior_covariance(self, p_theta: float) -> Sym4:
        a, b, c = self.p0
        return (a, 0.0, 0.0, 0.0, b, 0.0, 0.0, c, 0.0, p_theta)

    def _advance(self, t: float, dt: float) -> None:
        # the random walk stops adding variance at p_theta_max: where theta is barely identifiable
        # (steady braking, no excitation: v and theta explain the same slip) an ever growing
        # variance would let the noise drag theta along the unidentifiable direction
        q_theta = self.q_theta if self._P[9] < self._p_theta_cap else 0.0
        x, P, g1 = propagate_augmented(
            self._x,
            self._P,
            self._u,
            self._theta,
            dt,
            self.q_c,
            q_theta,
            self._model,
            self.max_substep_s,
        )
        self._t = t
        if not (is_covariance4(P) and all_finite(x)):
            self._diverged(self._x[1])
            return
        self._x, self._P, self._g1 = x, P, g1

    def _adapt_noise(self, e: float, p_omega_prior: float, dt_meas: float) -> None:
        """Covariance matching: R ~ mean(e^2 - P_omega,prior) over ``noise_window_s``."""
        if self.noise_window_s <= 0.0 or dt_meas <= 0.0:
            return
        beta = 1.0 - math.exp(-dt_meas / self.noise_window_s)
        r = self._r + beta * (e * e - p_omega_prior - self._r)
        lo, hi = self.noise_ratio_bounds
        r_min, r_max = lo * self.noise_variance, hi * self.noise_variance
        if r_min > r:  # min(max(r, r_min), r_max), without the builtin calls
            r = r_min
        if r_max < r:
            r = r_max
        self._r = r

    def _detect_change(self, nu: float) -> None:
        """Two-sided CUSUM on the normalised innovation; an alarm re-opens theta's variance."""
        k = self.cusum_drift
        pos = self._cusum_pos + nu - k
        neg = self._cusum_neg - nu - k
        pos = pos if pos > 0.0 else 0.0  # max(0.0, .) without the builtin call (NaN -> 0)
        neg = neg if neg > 0.0 else 0.0
        self._cusum_pos, self._cusum_neg = pos, neg
        threshold = self.cusum_threshold
        if pos <= threshold and neg <= threshold:
            return
        self.changes_detected += 1
        logger.debug("%s: road change detected at t=%.3f s", self.name, self._t)
        self._cusum_pos = self._cusum_neg = 0.0
        P = list(self._P)
        P[9] += self.jump_variance  # adding to a diagonal entry keeps P positive definite
        self._P = tuple(P)  # type: ignore[assignment]

    def _diverged(self, omega_rad_s: float) -> None:
        """Reset state and covariance to a sane prior around the measurement; keep theta."""
        self.divergence_resets += 1
        logger.warning(
            "%s: non-finite or non-PD state at t=%.6f s, reset #%d",
            self.name,
            self._t,
            self.divergence_resets,
        )
        w = omega_rad_s if math.isfinite(omega_rad_s) else 0.0
        self._x = (self.params.r * w, w, 0.0)
        self._P = self._prior_covariance(max(self._P[9], self.p_theta0))
        self._cusum_pos = self._cusum_neg = 0.0

    # -- read-only view ----------------------------------------------------------------------
    def _theta_variance(self) -> float:
        return self._P[9]

    def _state_covariance(self, prior: bool) -> list[list[float]]:
        """The (v, omega, z) block of the augmented covariance."""
        return [row[:3] for row in sym4_to_rows(self._P_prior if prior else self._P)[:3]]

    @property
    def noise_variance_estimate(self) -> float:
        """(rad/s)^2, the R in use (covariance matching, module doc)."""
        return self._r

    def snapshot(self) -> dict[str, Any]:
        return {
            "kind": self.name,
            "t_s": self._t,
            "t_meas_s": self._t_meas,
            "x": list(self._x),
            "P": [row[:3] for row in sym4_to_rows(self._P)[:3]],
            "P_augmented": sym4_to_rows(self._P),
            "theta": self._theta,
            "theta_var": self._P[9],
            "torque_nm": self._u,
            "observability_level": self._obs_level,
            "noise_variance_estimate": self._r,
            "t_reset_s": self._t_reset,
        }

    def restore(self, snapshot: dict[str, Any]) -> None:
        check_kind(snapshot, self.name)
        x = snapshot_field(snapshot, "x", (3,))
        Pa = snapshot_field(snapshot, "P_augmented", (4, 4))
        keys = ("t_s", "t_meas_s", "theta", "torque_nm", "observability_level")
        s = {k: float(snapshot_field(snapshot, k, ())) for k in keys}
        r = float(snapshot_field(snapshot, "noise_variance_estimate", ()))
        if not np.allclose(Pa, Pa.T, rtol=1e-9, atol=1e-15):
            raise InvalidInputError("snapshot: 'P_augmented' is not symmetric")
        sym: Sym4 = tuple(float(Pa[i, j]) for i in range(4) for j in range(i, 4))  # type: ignore[assignment]
        if not is_covariance4(sym):
            raise InvalidInputError("snapshot: 'P_augmented' is not positive definite")
        lo, hi = self.theta_bounds
        if not lo <= s["theta"] <= hi:
            raise InvalidInputError(f"snapshot: theta {s['theta']} outside [{lo}, {hi}]")
        if not 0.0 <= s["observability_level"] <= 1.0:
            raise InvalidInputError("snapshot: observability_level out of range")
        r_lo, r_hi = self.noise_ratio_bounds
        if not r_lo * self.noise_variance <= r <= r_hi * self.noise_variance:
            raise InvalidInputError(f"snapshot: noise_variance_estimate {r} out of range")
        self._x = (float(x[0]), float(x[1]), float(x[2]))
        self._P = sym
        self._theta = s["theta"]
        self._t, self._t_meas = s["t_s"], s["t_meas_s"]
        self._u, self._obs_level = s["torque_nm"], s["observability_level"]
        self._r = r
        self._g1 = 0.0
        self._observable = False
        self._cusum_pos = self._cusum_neg = 0.0
        self._p_theta_cap = self.p_theta_max
        self._t_reset = float(snapshot.get("t_reset_s", -math.inf))
