"""The vehicle estimator's parts: chi-square gate, radius calibration, drive-force offset."""

from __future__ import annotations

import math

import numpy as np
import pytest
from drive_helpers import PROFILE, cycle

from roadest_can.errors import InvalidInputError
from roadest_can.experiments.car_drive import drive, slip_for, steady_mu
from roadest_can.physics.lugre import steady_state_force
from roadest_can.vehicle.estimator import VehicleEstimator, VehicleInputs
from roadest_can.vehicle.profile import Wheel


def test_grid_model_is_the_lugre_steady_state() -> None:
    params = PROFILE.wheel_params(Wheel.FL)
    for v_r, v_w, theta in ((0.05, 20.0, 1.0), (-0.3, 12.0, 3.0), (1.5, 15.0, 6.0)):
        want = steady_state_force(v_r, v_w / params.r, theta, params) / params.Fn
        assert steady_mu(PROFILE, v_r, v_w, theta) == pytest.approx(want, rel=1e-9)
    s = slip_for(PROFILE, 0.3, 20.0, 1.0)
    assert s is not None and steady_mu(PROFILE, 20.0 * s, 20.0 * (1 + s), 1.0) == pytest.approx(0.3)
    assert slip_for(PROFILE, 0.3, 20.0, 6.0) is None  # beyond ice's peak


def test_wheel_speed_spike_is_gated_and_counted() -> None:
    est = VehicleEstimator(PROFILE)
    t = 0.0
    for k in range(200):
        t = k / 80.0
        wheels = dict.fromkeys(Wheel, 20.0)
        if k == 150:
            wheels[Wheel.RL] = 23.0  # 3 m/s off: far outside the gate
        est.step(t, wheels, VehicleInputs(accel_m_s2=0.0, brake_pressed=False))
    assert est.counters.innovation_rejects == 1
    assert est.v_m_s == pytest.approx(20.0, abs=0.02)


def test_radius_ratios_calibrate_while_coasting() -> None:
    est = VehicleEstimator(PROFILE)
    rng = np.random.default_rng(1)
    for k in range(80 * 60):
        wheels = {w: 20.0 * (1.01 if w is Wheel.FL else 1.0) + rng.normal(0, 0.02) for w in Wheel}
        est.step(k / 80.0, wheels, VehicleInputs(accel_m_s2=0.0, brake_pressed=False))
    assert est.radius_ratio[Wheel.FL] == pytest.approx(1 / 1.01, abs=1e-3)
    assert est.radius_ratio[Wheel.RL] == pytest.approx(1.0, abs=1e-3)


def test_drive_force_offset_is_learned_against_m_a() -> None:
    est = VehicleEstimator(PROFILE)
    offset_n = 150.0
    for s in drive(PROFILE, cycle, lambda t: 1.0, 40.0, seed=2):
        if s.brake_pressed:
            drive_n = 0.0
        else:
            resist = 0.5 * 1.2 * PROFILE.drag_area_m2 * s.v_m_s**2 + 0.01 * PROFILE.mass_kg * 9.81
            drive_n = PROFILE.mass_kg * (s.accel_m_s2) + resist + offset_n
        inputs = VehicleInputs(accel_m_s2=s.accel_m_s2, drive_force_n=drive_n,
                               brake_pressed=s.brake_pressed)  # fmt: skip
        est.step(s.t_s, s.wheels_m_s, inputs)
    assert est.force_offset_n == pytest.approx(offset_n, abs=40.0)
    assert math.isfinite(est.theta)


def test_not_finite_input_changes_nothing() -> None:
    est = VehicleEstimator(PROFILE)
    est.step(0.0, dict.fromkeys(Wheel, 10.0), VehicleInputs(accel_m_s2=0.0))
    est.step(0.0125, dict.fromkeys(Wheel, 10.0), VehicleInputs(accel_m_s2=0.0))
    v = est.v_m_s
    with pytest.raises(InvalidInputError):
        est.step(0.025, {**dict.fromkeys(Wheel, 10.0), Wheel.FL: math.nan}, VehicleInputs())
    with pytest.raises(InvalidInputError):
        est.step(0.0, dict.fromkeys(Wheel, 10.0), VehicleInputs())  # time going back
    assert est.v_m_s == v
