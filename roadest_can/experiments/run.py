"""Feed a simulated run through an estimator, sample by sample, as the gateway does.

At sample 0 the estimator is reset from the first measurement (``reset(t_0, y_0)``: v = r*omega,
z = 0, theta from its config). At every later sample ``k`` it is called exactly as the gateway
calls it: ``predict(t_k, u_{k-1})`` (the torque applied from ``t_{k-1}`` to ``t_k``, held), then
``update(t_k, y_k)``. The trace records the posterior after each sample.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from roadest_can.experiments.metrics import RunMetrics, score_run

if TYPE_CHECKING:
    from roadest_can.estimators.base import Estimator
    from roadest_can.physics.simulator import SimResult


@dataclass(frozen=True)
class EstimateTrace:
    """Posterior estimates at the sample instants of a run (N samples)."""

    estimator: str  #: the estimator's ``name``
    t_s: NDArray[np.float64]  #: (N,) s
    x_hat: NDArray[np.float64]  #: (N, 3) v [m/s], omega [rad/s], z [m]
    theta_hat: NDArray[np.float64]  #: (N,)
    theta_std: NDArray[np.float64]  #: (N,) the estimator's own 1-sigma of theta
    innovation_rad_s: NDArray[np.float64]  #: (N,) y_k - predicted omega (0 at the reset)

    def score(self, sim: SimResult, *, step_time_s: float = 2.0) -> RunMetrics:
        """Metrics of this trace against the truth of ``sim`` (the run it was made from)."""
        return score_run(
            sim.t_s, sim.x, sim.theta, self.x_hat, self.theta_hat, step_time_s=step_time_s
        )


def run_estimator(estimator: Estimator, sim: SimResult) -> EstimateTrace:
    """Run ``estimator`` over the measurements ``sim.y`` (module doc for the calling pattern)."""
    t_s, u, y = sim.t_s, sim.u, sim.y
    n = t_s.shape[0]
    x_hat = np.empty((n, 3))
    theta_hat = np.empty(n)
    theta_std = np.empty(n)
    innovation = np.zeros(n)
    times = t_s.tolist()  # python floats: the estimator's hot path is scalar arithmetic
    torques = u.tolist()
    omegas = y.tolist()
    estimator.reset(times[0], omegas[0])
    x_hat[0] = estimator.x
    theta_hat[0] = estimator.theta
    theta_std[0] = estimator.theta_std
    for k in range(1, n):
        estimator.predict(times[k], torques[k - 1])
        estimator.update(times[k], omegas[k])
        x_hat[k] = estimator.x
        theta_hat[k] = estimator.theta
        theta_std[k] = estimator.theta_std
        innovation[k] = estimator.innovation
    return EstimateTrace(estimator.name, t_s.copy(), x_hat, theta_hat, theta_std, innovation)
