"""Beyond the paper: the augmented EKF with an innovation-driven theta process noise.

A fixed random-walk density ``q_theta`` is a compromise: small, theta is smooth but follows a road
change slowly; large, it follows quickly but is noisy. Here ``q_theta`` stays small while the
innovations are consistent with the filter and is inflated only while they are not. The statistic
is the exponentially weighted mean of the normalised innovation ``e / sqrt(S)`` over
``window_s`` (weight ``alpha = 1 - exp(-dt/window_s)`` per measurement, so it is rate
independent), divided by its own standard deviation under consistency, ``sqrt(alpha/(2-alpha))``:
a z-score ``m`` that is N(0, 1) while the model (and theta) fit. A theta change makes the innovation
biased (the variance hardly changes at low slip sensitivity), so ``|m|`` rises; the density used in
the next prediction is

    q = q_theta + q_max * clip((|m| - gate) / gate, 0, 1)

Everything else (discretisation, Joseph update, clamping, confidence) is the augmented EKF's.
"""

from __future__ import annotations

import math
from typing import Any

from roadest_can.estimators.augmented_ekf import AugmentedEkf
from roadest_can.physics.params import VehicleParams


class AdaptiveEkf(AugmentedEkf):
    """Augmented EKF with innovation-driven ``q_theta`` (module doc)."""

    name = "adaptive_ekf"

    def __init__(
        self,
        params: VehicleParams,
        *,
        gate: float,
        window_s: float,
        q_max: float,
        q_theta: float,
        **kwargs: Any,
    ) -> None:
        self.gate = gate  #: z-score of the mean normalised innovation where inflation starts
        self.window_s = window_s  #: s, averaging time of the normalised innovation
        self.q_max = q_max  #: 1/s, largest added theta process-noise density
        self.q_theta_base = q_theta
        super().__init__(params, q_theta=q_theta, **kwargs)

    def reset(
        self, t_s: float, omega_rad_s: float, theta: float | None = None, v_m_s: float | None = None
    ) -> None:
        super().reset(t_s, omega_rad_s, theta, v_m_s)
        self._mean_nu = 0.0
        self._zscore = 0.0
        self.q[3, 3] = self.q_theta_base

    def update(self, t_s: float, omega_rad_s: float) -> None:
        t_before = self._t_meas
        super().update(t_s, omega_rad_s)
        dt = self._t_meas - t_before
        if dt <= 0.0:
            return
        alpha = 1.0 - math.exp(-dt / self.window_s)
        nu = self._innovation / math.sqrt(self._last_S)
        self._mean_nu += alpha * (nu - self._mean_nu)
        self._zscore = self._mean_nu / math.sqrt(alpha / (2.0 - alpha))
        excess = (abs(self._zscore) - self.gate) / self.gate if self.gate > 0 else 1.0
        self.q[3, 3] = self.q_theta_base + self.q_max * min(max(excess, 0.0), 1.0)

    @property
    def innovation_zscore(self) -> float:
        """The consistency statistic ``m`` of the module doc."""
        return self._zscore

    def snapshot(self) -> dict[str, Any]:
        snap = super().snapshot()
        snap["mean_normalised_innovation"] = self._mean_nu
        return snap

    def restore(self, snapshot: dict[str, Any]) -> None:
        super().restore(snapshot)
        self._mean_nu = float(snapshot.get("mean_normalised_innovation", 0.0))
        self._zscore = 0.0
        self.q[3, 3] = self.q_theta_base
