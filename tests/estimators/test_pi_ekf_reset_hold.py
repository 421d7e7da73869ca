"""The PI-EKF's reset hold is an explicit state: on after a reset, off once ``reset_hold_s`` of
updates have passed, carried through a snapshot taken during it."""

from __future__ import annotations

from roadest_can.estimators.config import EstimatorConfig, make_estimator
from roadest_can.estimators.kinds import EstimatorKind
from roadest_can.physics.params import load_vehicle_params

PARAMS = load_vehicle_params()


def _filter(reset_hold_s: float = 0.3):
    config = EstimatorConfig(kind=EstimatorKind.PI_EKF, reset_hold_s=reset_hold_s)
    return make_estimator(config, PARAMS)


def _drive(est, t0: float, t1: float, omega: float = 40.0, torque: float = 0.5) -> float:
    t = t0
    while t < t1 - 1e-9:
        t += 1e-3
        est.predict(t, torque)
        est.update(t, omega)
    return t


def test_the_hold_ends_after_reset_hold_s_of_updates() -> None:
    est = _filter()
    est.reset(0.0, 40.0)
    assert est.in_reset_hold
    t = _drive(est, 0.0, 0.2)
    assert est.in_reset_hold and "cov_x_theta" in est.snapshot()
    _drive(est, t, 0.35)
    assert not est.in_reset_hold and "cov_x_theta" not in est.snapshot()


def test_no_hold_when_reset_hold_s_is_zero() -> None:
    est = _filter(reset_hold_s=0.0)
    est.reset(0.0, 40.0)
    assert not est.in_reset_hold


def test_a_snapshot_taken_during_the_hold_restores_into_the_hold() -> None:
    est = _filter()
    est.reset(0.0, 40.0)
    t = _drive(est, 0.0, 0.1)
    snap = est.snapshot()
    other = _filter()
    other.reset(0.0, 40.0)
    _drive(other, 0.0, 0.5)
    assert not other.in_reset_hold
    other.restore(snap)
    assert other.in_reset_hold
    _drive(est, t, 0.2)
    _drive(other, t, 0.2)
    assert other.snapshot() == est.snapshot()
