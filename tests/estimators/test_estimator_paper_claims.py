"""The paper's claims as measured properties, at R = 0.1 on the paper's theta profile (braking).

Gains are picked on a small grid per estimator (the best for each, averaged over two seeds), so
neither side is handicapped by an arbitrary choice. If one of these fails, the measurement
contradicts the paper: report it, do not tune the test.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from estimator_plant import Run, braking, ise, paper_theta, run_through, simulate

from roadest_can.estimators.config import EstimatorConfig, make_estimator
from roadest_can.physics.params import load_vehicle_params

P = load_vehicle_params()
SEEDS = (11, 12)
K_I_GRID = (0.003, 0.01, 0.03)


@pytest.fixture(scope="module")
def truth() -> Run:
    return simulate(P, paper_theta, braking, duration_s=12.0)


def _noisy(run: Run, R: float, seed: int) -> Run:
    rng = np.random.default_rng(seed)
    return Run(
        run.t_s, run.x, run.u, run.theta, run.x[:, 1] + rng.normal(0, math.sqrt(R), run.t_s.size)
    )


def _mean_ise(run: Run, R: float, mapping: dict) -> float:
    total = 0.0
    for seed in SEEDS:
        noisy = _noisy(run, R, seed)
        est = make_estimator(EstimatorConfig.from_mapping({"kind": "pi_ekf", **mapping}), P)
        theta_hat, _ = run_through(est, noisy)
        total += ise(run.t_s, run.theta, theta_hat)
    return total / len(SEEDS)


def test_pi_ekf_beats_passivity_observer_at_r_0_1(truth):
    pi = min(_mean_ise(truth, 0.1, {"K_I": k, "noise_variance": 0.1}) for k in K_I_GRID)
    po = min(
        _mean_ise(truth, 0.1, {"kind": "passivity", "passivity": {"gamma": g}})
        for g in (0.3, 1.0, 3.0)
    )
    assert pi < po


def test_k_i_tuned_for_smaller_noise_is_worse_at_r_0_1(truth):
    def best_k_i(R: float) -> float:
        grid = (0.003, 0.01, 0.03, 0.1, 0.3)
        return min(grid, key=lambda k: _mean_ise(truth, R, {"K_I": k, "noise_variance": R}))

    k_small, k_right = best_k_i(0.01), best_k_i(0.1)
    assert k_small > k_right  # less noise, larger optimal gain (Fig. 6)
    at = {k: _mean_ise(truth, 0.1, {"K_I": k, "noise_variance": 0.1}) for k in (k_small, k_right)}
    assert at[k_small] > at[k_right]
