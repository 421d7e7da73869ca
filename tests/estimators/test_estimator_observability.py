"""No drift where theta is unobservable: standstill and free rolling hold theta, confidence low."""

from __future__ import annotations

import numpy as np
import pytest
from estimator_plant import run_through, simulate

from roadest_can.estimators.config import EstimatorConfig, make_estimator
from roadest_can.physics.params import load_vehicle_params

P = load_vehicle_params()
KINDS = ("pi_ekf", "passivity", "augmented_ekf", "adaptive_ekf")


def _cfg(kind: str) -> EstimatorConfig:
    return EstimatorConfig.from_mapping({"kind": kind, "K_I": 0.01, "theta0": 1.5})


@pytest.mark.parametrize("kind", KINDS)
@pytest.mark.parametrize("v0", [0.0, 20.0])  # standstill, free rolling (zero slip)
def test_theta_held_when_unobservable(kind, v0):
    run = simulate(P, lambda t: 1.0, lambda t: 0.0, duration_s=3.0, v0_m_s=v0,
                   noise_variance=0.1, seed=3)  # fmt: skip
    est = make_estimator(_cfg(kind), P)
    theta_hat, _ = run_through(est, run)
    assert np.max(np.abs(theta_hat - 1.5)) < 0.05  # held at its prior, not dragged by noise
    assert not est.observable
    assert est.confidence < 0.2


def _brake_then_release(kind: str):
    def torque(t):
        return -1.5 if t < 4.0 else 0.0

    run = simulate(P, lambda t: 1.25, torque, duration_s=6.0, noise_variance=0.01, seed=4)
    est = make_estimator(_cfg(kind), P)
    t, u, y = run.t_s.tolist(), run.u.tolist(), run.y.tolist()
    est.reset(t[0], y[0])
    seen = {}
    for k in range(1, len(t)):
        est.predict(t[k], u[k - 1])
        est.update(t[k], y[k])
        if k in (3999, len(t) - 1):
            seen[k] = (est.confidence, est.observable, est.theta)
    return seen[3999], seen[len(t) - 1]


def test_pi_ekf_confidence_rises_when_braking_and_drops_after():
    (c_brake, obs_brake, th_brake), (c_after, obs_after, _) = _brake_then_release("pi_ekf")
    assert obs_brake and c_brake > 0.5 and abs(th_brake - 1.25) < 0.1
    assert not obs_after and c_after < 0.5


@pytest.mark.parametrize(
    "kind",
    [
        pytest.param(
            "pi_ekf",
            marks=pytest.mark.xfail(
                reason="known limitation: after a brake release the fixed-gain integral term "
                "attributes the v-error transient to theta (about +0.16 before slip vanishes)"
            ),
        ),
        "augmented_ekf",
    ],
)
def test_theta_held_after_brake_release(kind):
    (_, _, th_brake), (_, _, th_after) = _brake_then_release(kind)
    assert abs(th_after - th_brake) < 0.05
