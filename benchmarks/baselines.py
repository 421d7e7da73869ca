"""The peers: the PI-EKF's equations run through filterpy's ExtendedKalmanFilter and plain numpy.

Both take their settings from a built :class:`~roadest_can.estimators.pi_ekf.PiEkf` and run the
same model (``roadest_can.kernels.lugre.linearise``: f and its analytic Jacobians) with the same
discretisation (``roadest_can.kernels.propagate``: substeps of at most ``max_substep_s``,
shortened for stiffness, second-order Taylor step and transition, brake lock), the same Joseph
form update and the same integral term (19). What differs is only how the matrix algebra is
done: numpy arrays (:class:`NumpyPiEkf`) or filterpy's ``predict()``/``update()`` with ``F``,
``Q``, ``HJacobian`` and ``Hx`` set per step (:class:`FilterpyPiEkf`), which is what a Python
user would write. The estimates must agree with the product to rounding; the benchmark reports
the largest difference.
"""

from __future__ import annotations

import math

import numpy as np
from filterpy.kalman import ExtendedKalmanFilter

from roadest_can.estimators.pi_ekf import PAPER_SAMPLE_S, PiEkf
from roadest_can.kernels.lugre import LugreConstants, linearise
from roadest_can.kernels.propagate import STIFF_LIMIT

_H = np.array([[0.0, 1.0, 0.0]])
_I3 = np.eye(3)


class NumpyPiEkf:
    """The PI-EKF on numpy arrays (x (3,1), P (3,3), W (3,1))."""

    name = "numpy_ekf"

    def __init__(self, like: PiEkf) -> None:
        self.ref = like
        self.params = like.params
        self.model = LugreConstants(like.params)  # bound once, as the product does
        self.q_c = np.diag(like.q_c)
        self.R = np.array([[like.noise_variance]])
        self.reset(0.0, 0.0)

    def reset(self, t_s: float, omega_rad_s: float, theta: float | None = None) -> None:
        ref = self.ref
        lo, hi = ref.theta_bounds
        th = ref.theta0 if theta is None else theta
        self.t = self.t_meas = self.t_reset = t_s
        self._set_state(np.array([[self.params.r * omega_rad_s], [omega_rad_s], [0.0]]))
        self._set_cov(np.diag(ref.p0).astype(float))
        self.W = np.zeros((3, 1))
        self.G = np.zeros(3)
        self.theta = min(max(th, lo), hi)
        self.theta_var = (0.5 * (hi - lo)) ** 2
        self.u = 0.0
        self.innovation = 0.0
        self.obs_level = 0.0

    def seed_from(self, pi: PiEkf) -> None:
        """Take the product filter's whole state (after its reset hold, in the 3-state form).

        The first ``reset_hold_s`` after a reset the PI-EKF carries the joint (x, theta)
        covariance (its small-R start-up fix); these peers implement the steady-state equations
        only, so a comparison starts from the product's state at the end of the hold.
        """
        if pi.in_reset_hold:  # still inside the hold
            raise ValueError("seed_from: the PI-EKF is still in its reset hold")
        self.t, self.t_meas, self.t_reset = pi._t, pi._t_meas, pi._t_reset
        self._set_state(np.array(pi._x, dtype=float).reshape(3, 1))
        p00, p01, p02, p11, p12, p22 = pi._P
        self._set_cov(np.array([[p00, p01, p02], [p01, p11, p12], [p02, p12, p22]]))
        self.W = np.array(pi._W, dtype=float).reshape(3, 1)
        self.G = np.array(pi._G, dtype=float)
        self.theta, self.theta_var = pi._theta, pi._theta_var
        self.u, self.innovation, self.obs_level = pi._u, pi._innovation, pi._obs_level

    # state storage: plain arrays here, the filterpy object in the subclass
    def _set_state(self, x: np.ndarray) -> None:
        self.x = x

    def _state(self) -> np.ndarray:
        return self.x

    def _set_cov(self, P: np.ndarray) -> None:
        self.P = P

    def _cov(self) -> np.ndarray:
        return self.P

    def _predict_cov(self, Phi: np.ndarray, x_new: np.ndarray, Q: np.ndarray) -> None:
        self.x = x_new
        self.P = Phi @ self.P @ Phi.T + Q

    def _correct(self, y: float) -> tuple[float, float, np.ndarray]:
        """Measurement update; returns (innovation, S, K)."""
        x, P = self.x, self.P
        e = y - x[1, 0]
        S = P[1, 1] + self.R[0, 0]
        K = P @ _H.T / S
        I_KH = _I3 - K @ _H
        self.P = I_KH @ P @ I_KH.T + K @ self.R @ K.T
        self.x = x + K * e
        return e, S, K

    # -- the estimator interface ---------------------------------------------------------------
    def predict(self, t_s: float, torque_nm: float) -> None:
        self.u = torque_nm
        self._advance(t_s, t_s - self.t)

    def _advance(self, t_s: float, dt: float) -> None:
        model, u, theta, ref = self.model, self.u, self.theta, self.ref
        x = self._state()
        remaining = dt
        while remaining > 0.0:
            v, w, z = float(x[0, 0]), float(x[1, 0]), float(x[2, 0])
            lin = linearise(v, w, z, u, theta, model)
            A = np.array(lin.dfdx)
            f = np.array(lin.f)
            G = np.array(lin.dfdtheta)
            if u < 0.0 and w <= 0.0 and f[1] <= 0.0:  # brake lock
                w = 0.0
                f[1] = G[1] = 0.0
                A[1, :] = 0.0
            stiff = max(abs(A[0, 0]), abs(A[1, 1]), abs(A[2, 2]))
            h = remaining if remaining <= ref.max_substep_s else ref.max_substep_s
            if h * stiff > STIFF_LIMIT:
                h = STIFF_LIMIT / stiff
            remaining -= h
            if remaining < 1e-12:
                remaining = 0.0
            hh = 0.5 * h * h
            x_new = np.array([[v], [w], [z]]) + (h * f + hh * (A @ f)).reshape(3, 1)
            if u < 0.0 and x_new[1, 0] < 0.0:
                x_new[1, 0] = 0.0
                G[1] = 0.0
            Phi = _I3 + h * A + hh * (A @ A)
            self.W = Phi @ self.W + ((h * _I3 + hh * A) @ G).reshape(3, 1)
            self._predict_cov(Phi, x_new, self.q_c * h)
            x = self._state()
            self.G = G
        self.t = t_s
        lo, hi = ref.theta_bounds
        self.theta_var = min(self.theta_var + ref.q_theta * dt, (hi - lo) ** 2)

    def update(self, t_s: float, omega_rad_s: float) -> None:
        ref = self.ref
        dt = t_s - self.t
        if dt > 0.0:
            self._advance(t_s, dt)
        psi = float(self.W[1, 0])
        e, S, K = self._correct(omega_rad_s)
        x = self._state()
        if self.u < 0.0 and x[1, 0] < 0.0:
            x[1, 0] = 0.0
        dt_meas = t_s - self.t_meas
        scale = ref.k_i * dt_meas / PAPER_SAMPLE_S
        strength = abs(float(self.G[1]))
        if ref.sensitivity == "paper":
            d, observable = ref.paper_sign, True
        else:
            settled = t_s - self.t_reset >= ref.reset_hold_s
            observable = settled and strength >= ref.observability_threshold
            d = float(self.G[1]) / (strength + ref.sensitivity_knee) if observable else 0.0
        gain = scale * d
        lo, hi = ref.theta_bounds
        self.theta = min(max(self.theta + gain * e, lo), hi)
        var = (1.0 - gain * psi) ** 2 * self.theta_var + gain * gain * S
        self.theta_var = min(var, (hi - lo) ** 2)
        self.W = self.W - K * psi
        self.innovation = e
        self.t_meas = t_s
        alpha = 1.0 - math.exp(-dt_meas / ref.observability_tau_s)
        self.obs_level += alpha * ((1.0 if observable else 0.0) - self.obs_level)

    @property
    def state(self) -> np.ndarray:
        return self._state().ravel().copy()


class FilterpyPiEkf(NumpyPiEkf):
    """The same filter with the Kalman algebra done by ``filterpy.kalman.ExtendedKalmanFilter``."""

    name = "filterpy_ekf"

    def __init__(self, like: PiEkf) -> None:
        self.kf = ExtendedKalmanFilter(dim_x=3, dim_z=1)
        super().__init__(like)
        self.kf.R = self.R.copy()
        self._x_next: np.ndarray | None = None
        # filterpy's predict() calls predict_x(u) for the state; ours is the Taylor-2 step
        self.kf.predict_x = self._predict_x  # type: ignore[method-assign]

    def _set_state(self, x: np.ndarray) -> None:
        self.kf.x = x

    def _state(self) -> np.ndarray:
        return self.kf.x

    def _set_cov(self, P: np.ndarray) -> None:
        self.kf.P = P

    def _cov(self) -> np.ndarray:
        return self.kf.P

    def _predict_x(self, u: object = 0) -> None:
        assert self._x_next is not None
        self.kf.x = self._x_next

    def _predict_cov(self, Phi: np.ndarray, x_new: np.ndarray, Q: np.ndarray) -> None:
        self.kf.F = Phi
        self.kf.Q = Q
        self._x_next = x_new
        self.kf.predict()

    def _correct(self, y: float) -> tuple[float, float, np.ndarray]:
        kf = self.kf
        kf.update(np.array([[y]]), HJacobian=_h_jacobian, Hx=_hx)
        return float(kf.y[0, 0]), float(kf.S[0, 0]), kf.K


def _h_jacobian(x: np.ndarray) -> np.ndarray:
    return _H


def _hx(x: np.ndarray) -> np.ndarray:
    return x[1:2]
