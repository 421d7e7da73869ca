"""The wheel-speed innovation of the one-wheel EKFs: its chi-square gate and its diagnostics.

Every measurement update of ``pi_ekf`` and ``change_ekf`` has the scalar innovation
``e = y - omega_prior`` with variance ``S = P_omega,prior + R`` and the normalised innovation
squared ``NIS = e^2 / S``, chi-square with 1 degree of freedom while the filter is consistent.

**Gate.** A sample with ``NIS > threshold_nis`` is not fed to the update (the state stays the
prior, only the time advances) and is counted: an in-range but implausible wheel speed (a spike, a
glitch that passed CRC and counter) cannot move the estimate. The default threshold 30 is a
chi-square(1) tail of 4e-8 (5.5 sigma), far beyond any innovation of the paper's correct-data runs
(their largest NIS is in ``docs/estimators.md``). A model that has lost the data (every innovation
large) must not be locked out for good: after ``max_gated_s`` of consecutive gating the samples
are taken again; the consistency monitor (:mod:`roadest_can.estimators.consistency`) then sees
the large NIS and the status says so.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

NEVER = -math.inf  #: ``gated_since_s`` while the last sample passed the gate


class InnovationGate:
    """Chi-square (1 dof) gate on the scalar wheel-speed innovation (module doc)."""

    def __init__(self, threshold_nis: float, max_gated_s: float) -> None:
        self.threshold_nis = threshold_nis  #: NIS above which a sample is rejected
        self.max_gated_s = max_gated_s  #: s of consecutive rejections after which samples pass
        self.rejected = 0  #: samples rejected since construction
        self.gated_since_s = NEVER  #: time of the first of the current run of rejections

    def admits(self, t_s: float, nis: float) -> bool:
        """Whether the measurement at ``t_s`` with ``nis`` may update the filter (counts it)."""
        if nis <= self.threshold_nis:
            self.gated_since_s = NEVER
            return True
        if self.gated_since_s == NEVER:
            self.gated_since_s = t_s
        if t_s - self.gated_since_s > self.max_gated_s:
            return True  # the model has lost the data: follow it again (the monitor flags it)
        self.rejected += 1
        return False

    def restart(self) -> None:
        """Forget a run of rejections (a filter reset)."""
        self.gated_since_s = NEVER


@dataclass(frozen=True)
class UpdateDiagnostics:
    """The last measurement update, as filterpy's EKF keeps it (shapes in brackets)."""

    t_s: float  #: s, time of the measurement
    x_prior: np.ndarray  #: [3] v [m/s], omega [rad/s], z [m] before the update
    P_prior: np.ndarray  #: [3, 3] their covariance before the update
    theta_prior: float  #: theta before the update
    x_post: np.ndarray  #: [3] after the update (the prior again if the sample was gated)
    P_post: np.ndarray  #: [3, 3]
    theta_post: float
    innovation: float  #: rad/s, y - omega_prior
    innovation_variance: float  #: (rad/s)^2, S = P_omega,prior + R
    nis: float  #: normalised innovation squared e^2 / S (chi-square, 1 dof, if consistent)
    gated: bool  #: the sample failed the chi-square gate and did not update the filter

    @property
    def log_likelihood(self) -> float:
        """log N(e; 0, S) of the innovation."""
        return -0.5 * (math.log(2.0 * math.pi * self.innovation_variance) + self.nis)
