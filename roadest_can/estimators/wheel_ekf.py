"""What the PI-EKF and the change EKF share: one wheel-speed update (``H = e_omega``) at a time.

:class:`WheelSpeedEkf` holds the state both keep, ``x = (v, omega, z)`` and theta at ``t_s``, the
statistics of the last update (prior, innovation ``e``, its variance ``S``, ``NIS = e^2/S``,
whether the chi-square gate rejected it) and the filterpy-style view of them: properties and
:meth:`~WheelSpeedEkf.diagnostics`. A subclass owns its covariance ``P`` (3x3 with theta a
parameter, or 4x4 with theta a state) and implements :meth:`~WheelSpeedEkf._advance` (the
prediction over ``dt``), :meth:`~WheelSpeedEkf._theta_variance` and
:meth:`~WheelSpeedEkf._state_covariance`.
"""

from __future__ import annotations

import math

import numpy as np

from roadest_can.estimators.base import step_inputs
from roadest_can.estimators.innovation import InnovationGate, UpdateDiagnostics
from roadest_can.kernels.propagate import Vec3


class WheelSpeedEkf:
    """The shared state and view of the one-wheel EKFs (module doc)."""

    gate: InnovationGate  #: chi-square gate of the wheel-speed innovation
    theta_std_ref: float  #: theta std at which the confidence is halved (times observability)
    observability_tau_s: float  #: s, time constant of the observability level

    def _start(self, t: float, x: Vec3, theta: float, S: float) -> None:
        """A reset: state ``x`` and ``theta`` at ``t`` (s), no update yet (its ``S`` a prior's)."""
        self._t = t
        self._t_meas = t  #: s, the last measurement
        self._t_reset = t
        self._x: Vec3 = x
        self._theta = theta
        self._u = 0.0  #: N m, the torque held since the last predict
        self._innovation = 0.0
        self._observable = False
        self._obs_level = 0.0  #: 0..1, low-passed observability
        self._x_prior: Vec3 = x
        self._theta_prior = theta
        self._S = S
        self._nis = 0.0
        self._t_update = t
        self._gated = False
        self.gate.restart()

    # -- interface ---------------------------------------------------------------------------
    def predict(self, t_s: float, torque_nm: float) -> None:
        t, dt, self._u = step_inputs("predict", t_s, self._t, "torque_nm", torque_nm)
        self._advance(t, dt)

    # -- what a subclass implements ----------------------------------------------------------
    def _advance(self, t: float, dt: float) -> None:
        """Predict over ``dt`` (s) to ``t`` with the held torque."""
        raise NotImplementedError

    def _theta_variance(self) -> float:
        """The variance of theta now."""
        raise NotImplementedError

    def _state_covariance(self, prior: bool) -> list[list[float]]:
        """[3][3] rows of the covariance of ``(v, omega, z)``, now or (``prior``) before the last
        update."""
        raise NotImplementedError

    # -- the update's bookkeeping ------------------------------------------------------------
    def _admit(self, t: float, e: float, S: float) -> bool:
        """Record the prior and the innovation statistics; False if the chi-square gate rejects
        the sample (then the filter stays at its prior, as if the sample had not come). The
        subclass records its ``P`` prior."""
        nis = e * e / S
        self._x_prior, self._theta_prior = self._x, self._theta
        self._S, self._nis, self._t_update = S, nis, t
        self._gated = not self.gate.admits(t, nis)
        if self._gated:
            self._innovation = e
        return not self._gated

    def _after_update(self, t: float, e: float) -> None:
        """The innovation and time of an admitted update; ``observable`` low-passed over
        ``observability_tau_s``."""
        alpha = 1.0 - math.exp(-(t - self._t_meas) / self.observability_tau_s)
        self._obs_level += alpha * ((1.0 if self._observable else 0.0) - self._obs_level)
        self._innovation = e
        self._t_meas = t

    # -- read-only view ----------------------------------------------------------------------
    @property
    def t_s(self) -> float:
        return self._t

    @property
    def state(self) -> Vec3:
        return self._x

    @property
    def x(self) -> np.ndarray:
        return np.array(self._x)

    @property
    def P(self) -> np.ndarray:
        """[3, 3] covariance of ``(v, omega, z)``."""
        return np.array(self._state_covariance(False))

    @property
    def theta(self) -> float:
        return self._theta

    @property
    def theta_std(self) -> float:
        return math.sqrt(self._theta_variance())

    @property
    def innovation(self) -> float:
        return self._innovation

    @property
    def observable(self) -> bool:
        return self._observable

    @property
    def confidence(self) -> float:
        ref2 = self.theta_std_ref * self.theta_std_ref
        return self._obs_level * ref2 / (ref2 + self._theta_variance())

    @property
    def innovation_variance(self) -> float:
        """(rad/s)^2, S of the last update."""
        return self._S

    @property
    def nis(self) -> float:
        """Normalised innovation squared e^2/S of the last update."""
        return self._nis

    @property
    def gated(self) -> bool:
        """The last wheel-speed sample failed the chi-square gate."""
        return self._gated

    def diagnostics(self) -> UpdateDiagnostics:
        """The last measurement update (prior, posterior, innovation, S, NIS), filterpy style."""
        return UpdateDiagnostics(
            self._t_update,
            np.array(self._x_prior),
            np.array(self._state_covariance(True)),
            self._theta_prior,
            np.array(self._x),
            np.array(self._state_covariance(False)),
            self._theta,
            self._innovation,
            self._S,
            self._nis,
            self._gated,
        )
