"""change_ekf: beats the tuned PI-EKF on shortened scenarios; its scalar propagation is right."""

from __future__ import annotations

import math

import numpy as np
import pytest

from roadest_can.errors import ConfigError
from roadest_can.estimators.config import EstimatorConfig, make_estimator
from roadest_can.estimators.discretise import propagate, propagate_augmented
from roadest_can.experiments.run import run_estimator
from roadest_can.physics.params import load_vehicle_params
from roadest_can.physics.scenario import load_scenario
from roadest_can.physics.simulator import simulate

P = load_vehicle_params()
SEEDS = (0, 1)


def _mean_ise(kind: str, scenario: str, duration_s: float) -> float:
    sc = load_scenario(scenario).replace(duration_s=duration_s)
    ises = []
    for seed in SEEDS:
        sim = simulate(sc, P, seed=seed)
        est = make_estimator(EstimatorConfig.from_mapping({"kind": kind}), P)
        ises.append(run_estimator(est, sim).score(sim).ise_theta)
    return float(np.mean(ises))


@pytest.mark.parametrize(
    ("scenario", "duration_s"),
    [("paper", 8.0), ("paper_traction", 8.0), ("paper_100hz", 12.0), ("ice_patch", 5.0)],
)
def test_change_ekf_beats_pi_ekf_by_a_margin(scenario, duration_s):
    """Braking, traction, 100 Hz and a large road change: at least 20 % lower theta ISE."""
    pi = _mean_ise("pi_ekf", scenario, duration_s)
    change = _mean_ise("change_ekf", scenario, duration_s)
    assert change < 0.8 * pi, (change, pi)


def test_augmented_propagation_reduces_to_the_state_propagation():
    """With no theta uncertainty the 4x4 recursion is the 3x3 one of the PI-EKF."""
    x, P3 = (25.0, 98.0, -0.01), (0.5, 0.01, 1e-4, 0.1, 2e-5, 1e-4)
    q_c = (1e-6, 1e-4, 1e-10)
    xa, Pa, _ = propagate_augmented(
        x, (P3[0], P3[1], P3[2], 0.0, P3[3], P3[4], 0.0, P3[5], 0.0, 0.0),
        -1.8, 1.2, 0.01, q_c, 0.0, P, 1e-3,
    )  # fmt: skip
    x3, Pn, _, _ = propagate(x, P3, (0.0, 0.0, 0.0), -1.8, 1.2, 0.01, q_c, P, 1e-3)
    assert np.allclose(xa, x3, rtol=1e-12)
    assert np.allclose([Pa[0], Pa[1], Pa[2], Pa[4], Pa[5], Pa[7]], Pn, rtol=1e-10, atol=1e-18)
    assert Pa[3] == Pa[6] == Pa[8] == Pa[9] == 0.0


def test_augmented_propagation_matches_numpy():
    """The written-out cross-covariance terms against F P F^T + Q h for one substep."""
    from roadest_can.physics.lugre import linearise

    x = (25.0, 98.0, -0.01)
    Pa = np.diag([0.5, 0.1, 1e-4, 0.01])
    Pa[0, 3] = Pa[3, 0] = 1e-3
    Pa[1, 3] = Pa[3, 1] = -2e-3
    sym = tuple(float(Pa[i, j]) for i in range(4) for j in range(i, 4))
    q = np.diag([1e-6, 1e-4, 1e-10, 3e-3])
    h = 2e-4  # one substep (below the stiffness limit)
    lin = linearise(*x, -1.8, 1.2, P)
    A, G = np.array(lin.dfdx), np.array(lin.dfdtheta)
    B = h * np.eye(3) + 0.5 * h * h * A
    F = np.eye(4)
    F[:3, :3] = np.eye(3) + A @ B
    F[:3, 3] = B @ G
    expected = F @ Pa @ F.T + q * h
    _, got, _ = propagate_augmented(x, sym, -1.8, 1.2, h, (1e-6, 1e-4, 1e-10), 3e-3, P, 1e-3)  # type: ignore[arg-type]
    assert np.allclose(got, [expected[i, j] for i in range(4) for j in range(i, 4)], rtol=1e-9)


def test_change_ekf_learns_a_wrong_configured_noise():
    """Configured R = 1 on R = 0.1 data: the covariance-matching estimate comes down near 0.1."""
    sc = load_scenario("paper").replace(duration_s=6.0)
    sim = simulate(sc, P, seed=5)
    est = make_estimator(
        EstimatorConfig.from_mapping({"kind": "change_ekf", "noise_variance": 1.0}), P
    )
    run_estimator(est, sim)
    assert 0.07 < est.noise_variance_estimate < 0.2  # type: ignore[attr-defined]


def test_change_ekf_detects_the_ice_patch():
    sc = load_scenario("ice_patch").replace(duration_s=5.0)
    sim = simulate(sc, P, seed=2)
    est = make_estimator(EstimatorConfig.from_mapping({"kind": "change_ekf"}), P)
    run_estimator(est, sim)
    assert est.changes_detected >= 1  # type: ignore[attr-defined]
    assert math.isclose(est.theta, 2.5, abs_tol=0.15)


def test_change_gains_are_validated():
    with pytest.raises(ConfigError, match="change.cusum_threshold"):
        EstimatorConfig.from_mapping({"kind": "change_ekf", "change": {"cusum_threshold": 0}})
