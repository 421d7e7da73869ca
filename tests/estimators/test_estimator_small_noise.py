"""The PI-EKF at small measurement noise: no false sliding state after the reset.

Regression for the start-up divergence (``roadest_can.estimators.pi_ekf``, "Start-up"): with
R = 0.001 .. 0.0018 the noise draws below walked ``v`` 5-12 m/s low within the first 0.6 s of the
paper scenario (theta held at its true value, whatever K_I) and gave a theta ISE 100 times that of
the other draws. The draws are those of ``roadest_can.physics.simulator`` with the scenario's
``seed`` replaced, so the seeds mean what they meant in the report.
"""

from __future__ import annotations

import numpy as np
import pytest

from roadest_can.estimators.config import EstimatorConfig, PiEkfGains, make_estimator
from roadest_can.estimators.kinds import EstimatorKind
from roadest_can.experiments.run import run_estimator
from roadest_can.physics.params import load_vehicle_params
from roadest_can.physics.scenario import load_scenario
from roadest_can.physics.simulator import SimResult, simulate

PI_EKF = EstimatorKind.PI_EKF

P = load_vehicle_params()
DURATION_S = 3.0  # the divergence develops in 0-0.6 s; the wet step at 2 s is included
K_I = 0.1  # near the tuned value at these R; fixed so the test does not depend on the table
FAILING_SEEDS = (3, 4, 11)
NEIGHBOUR_SEEDS = (0, 1, 2)  # draws that never diverged


def _run(R: float, seed: int) -> tuple[float, float]:
    """(max |v error| [m/s], ISE of theta) of the PI-EKF on one noise draw."""
    scenario = load_scenario("paper").replace(noise_variance=R, seed=seed, duration_s=DURATION_S)
    sim: SimResult = simulate(scenario, P)
    est = make_estimator(EstimatorConfig(PI_EKF, noise_variance=R, pi_ekf=PiEkfGains(K_I=K_I)), P)
    trace = run_estimator(est, sim)
    v_error = float(np.max(np.abs(trace.x_hat[:, 0] - sim.x[:, 0])))
    return v_error, trace.score(sim).ise_theta


@pytest.mark.parametrize("R", [0.001, 0.00178])
def test_small_noise_does_not_drive_v_into_a_false_sliding_state(R):
    neighbours = [_run(R, seed) for seed in NEIGHBOUR_SEEDS]
    typical_ise = float(np.median([ise for _, ise in neighbours]))
    for seed in FAILING_SEEDS:
        v_error, ise = _run(R, seed)
        # 0.5-1 m/s is the start-up error of v = r*omega on every draw; the divergence was 5-12
        assert v_error < 2.0, f"seed {seed}: v off by {v_error:.2f} m/s"
        assert ise < 3.0 * typical_ise, f"seed {seed}: ISE {ise:.4f} vs typical {typical_ise:.4f}"
