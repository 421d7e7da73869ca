"""change_ekf: beats the tuned PI-EKF on held-out noise seeds; its scalar propagation is right."""

from __future__ import annotations

import math

import numpy as np
import pytest

from roadest_can.errors import ConfigError
from roadest_can.estimators.config import EstimatorConfig, make_estimator
from roadest_can.experiments.run import run_estimator
from roadest_can.kernels.lugre import LugreConstants
from roadest_can.kernels.propagate import propagate, propagate_augmented
from roadest_can.physics.params import load_vehicle_params
from roadest_can.physics.scenario import load_scenario
from roadest_can.physics.simulator import simulate

P = load_vehicle_params()
#: noise seeds disjoint from the K_I table's tuning seeds (0-4) and change_ekf's (0-4), as in
#: ``roadest-can paper`` (FIRST_SEED = 1000)
HELD_OUT_SEEDS = (1000, 1001, 1002, 1003, 1004)


def _mean_ise(kind: str, scenario: str, duration_s: float, seeds: tuple[int, ...]) -> float:
    sc = load_scenario(scenario).replace(duration_s=duration_s)
    ises = []
    for seed in seeds:
        sim = simulate(sc, P, seed=seed)
        est = make_estimator(EstimatorConfig.from_mapping({"kind": kind}), P)
        ises.append(run_estimator(est, sim).score(sim).ise_theta)
    return float(np.mean(ises))


@pytest.mark.parametrize("scenario", ["paper", "paper_traction"])
def test_change_ekf_beats_pi_ekf_by_20_percent_on_held_out_seeds(scenario):
    """Full 12 s braking and traction, seeds 1000-1004: at least 20 % lower theta ISE.

    Measured (``scripts/compare_estimators.py --seeds 1000,1001,1002,1003,1004``): ratio 0.76 on
    paper, 0.74 on paper_traction. On the K_I table's own tuning seeds 0-4 the margin on paper is
    smaller (0.81); on the first 8 s only it is 0.80-0.89 (the filter gains most in the steady
    parts, the PI-EKF is as fast on the 0.25 step at 2 s), so the test runs the whole scenario.
    """
    pi = _mean_ise("pi_ekf", scenario, 12.0, HELD_OUT_SEEDS)
    change = _mean_ise("change_ekf", scenario, 12.0, HELD_OUT_SEEDS)
    assert change < 0.8 * pi, (change, pi)


@pytest.mark.parametrize(("scenario", "duration_s"), [("paper_100hz", 12.0), ("ice_patch", 5.0)])
def test_change_ekf_halves_the_pi_ekf_error_at_100hz_and_on_ice(scenario, duration_s):
    """100 Hz and a large road change, seeds 1000-1001: measured ratio 0.26 and 0.29."""
    pi = _mean_ise("pi_ekf", scenario, duration_s, HELD_OUT_SEEDS[:2])
    change = _mean_ise("change_ekf", scenario, duration_s, HELD_OUT_SEEDS[:2])
    assert change < 0.5 * pi, (change, pi)


def test_augmented_propagation_reduces_to_the_state_propagation():
    """With no theta uncertainty the 4x4 recursion is the 3x3 one of the PI-EKF."""
    x, P3 = (25.0, 98.0, -0.01), (0.5, 0.01, 1e-4, 0.1, 2e-5, 1e-4)
    q_c = (1e-6, 1e-4, 1e-10)
    xa, Pa, _ = propagate_augmented(
        x, (P3[0], P3[1], P3[2], 0.0, P3[3], P3[4], 0.0, P3[5], 0.0, 0.0),
        -1.8, 1.2, 0.01, q_c, 0.0, LugreConstants(P), 1e-3,
    )  # fmt: skip
    x3, Pn, _, _ = propagate(x, P3, (0.0, 0.0, 0.0), -1.8, 1.2, 0.01, q_c, LugreConstants(P), 1e-3)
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
    _, got, _ = propagate_augmented(
        x, sym, -1.8, 1.2, h, (1e-6, 1e-4, 1e-10), 3e-3, LugreConstants(P), 1e-3
    )  # type: ignore[arg-type]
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
