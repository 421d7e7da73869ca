"""A brake holds a stopped wheel: estimators hold theta, keep omega >= 0, report unobservable."""

from __future__ import annotations

import numpy as np
import pytest

from roadest_can.estimators.config import EstimatorConfig, make_estimator
from roadest_can.physics.params import load_vehicle_params
from roadest_can.physics.scenario import load_scenario
from roadest_can.physics.simulator import simulate

P = load_vehicle_params()
KINDS = ("pi_ekf", "passivity", "augmented_ekf", "adaptive_ekf", "change_ekf")


@pytest.mark.parametrize("kind", KINDS)
def test_theta_held_and_omega_non_negative_when_the_brake_locks(kind):
    # brake_to_standstill from 2 m/s: the car stops and the wheel locks near t = 2.6 s
    sc = load_scenario("brake_to_standstill").replace(v0_m_s=2.0, duration_s=5.0)
    sim = simulate(sc, P, seed=7)
    assert sim.locked[-1] and sim.locked.sum() > 1000  # more than a second locked
    est = make_estimator(EstimatorConfig.from_mapping({"kind": kind, "K_I": 0.01}), P)
    t, u, y = sim.t_s.tolist(), sim.u.tolist(), sim.y.tolist()
    est.reset(t[0], y[0])
    lock_start = int(np.argmax(sim.locked))
    theta_at_lock = omega_min = None
    for k in range(1, len(t)):
        est.predict(t[k], u[k - 1])
        est.update(t[k], y[k])
        if k == lock_start + 200:  # 0.2 s into the lock
            theta_at_lock = est.theta
        if k > lock_start:
            omega_min = est.x[1] if omega_min is None else min(omega_min, est.x[1])
            if k > lock_start + 200:
                assert not est.observable
    assert omega_min is not None and omega_min >= 0.0
    assert abs(est.theta - theta_at_lock) < 1e-9  # held exactly, not dragged by noise
    assert abs(est.theta - 1.0) < 0.2
