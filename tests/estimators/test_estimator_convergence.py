"""Noise-free convergence of every estimator, braking and traction, at 1 kHz and 100 Hz."""

from __future__ import annotations

import numpy as np
import pytest
from estimator_plant import braking, ise, paper_theta, run_through, simulate, traction

from roadest_can.estimators.config import EstimatorConfig, make_estimator
from roadest_can.physics.params import load_vehicle_params

P = load_vehicle_params()
CONFIGS = {
    "pi_ekf": {"kind": "pi_ekf", "K_I": 1.0, "noise_variance": 1e-3},
    "passivity": {"kind": "passivity", "passivity": {"gamma": 10.0}},
    "augmented_ekf": {"kind": "augmented_ekf", "q_theta": 0.1, "noise_variance": 1e-3},
    "adaptive_ekf": {"kind": "adaptive_ekf", "q_theta": 0.1, "noise_variance": 1e-3},
}


@pytest.fixture(scope="module")
def runs():
    return {
        (name, rate): simulate(P, paper_theta, torque, duration_s=12.0, rate_hz=rate)
        for name, torque in (("braking", braking), ("traction", traction))
        for rate in (1000.0, 100.0)
    }


@pytest.mark.parametrize("kind", sorted(CONFIGS))
@pytest.mark.parametrize("regime", ["braking", "traction"])
def test_noise_free_theta_converges(runs, kind, regime):
    run = runs[(regime, 1000.0)]
    est = make_estimator(EstimatorConfig.from_mapping(CONFIGS[kind]), P)
    theta_hat, x_hat = run_through(est, run)
    assert abs(theta_hat[-1] - run.theta[-1]) < 0.02 * run.theta[-1]
    assert abs(theta_hat[3999] - 1.25) < 0.03  # the 2 s step to wet is followed within 2 s
    assert ise(run.t_s, run.theta, theta_hat) < 0.02
    assert np.max(np.abs(x_hat[-1000:, 0] - run.x[-1000:, 0])) < 0.05  # v, m/s


@pytest.mark.parametrize("regime", ["braking", "traction"])
def test_pi_ekf_tracks_at_100_hz_with_the_1_khz_config(runs, regime):
    """K_I is per 1 ms and scaled by the measurement interval: one config for both rates."""
    for rate in (1000.0, 100.0):
        run = runs[(regime, rate)]
        est = make_estimator(EstimatorConfig.from_mapping(CONFIGS["pi_ekf"]), P)
        theta_hat, _ = run_through(est, run)
        assert abs(theta_hat[-1] - run.theta[-1]) < 0.03 * run.theta[-1], rate
        assert est.divergence_resets == 0


def test_paper_sign_is_right_for_braking_and_diverges_in_traction(runs):
    """The literal eq. (19) (one fixed sign) works braking and fails traction: the motivation."""
    cfg = dict(CONFIGS["pi_ekf"], sensitivity="paper")
    est = make_estimator(EstimatorConfig.from_mapping(cfg), P)
    theta_brake, _ = run_through(est, runs[("braking", 1000.0)])
    assert abs(theta_brake[-1] - 1.667) < 0.03
    est = make_estimator(EstimatorConfig.from_mapping(cfg), P)
    theta_trac, _ = run_through(est, runs[("traction", 1000.0)])
    assert abs(theta_trac[-1] - 1.667) > 1.0  # runs into a bound
