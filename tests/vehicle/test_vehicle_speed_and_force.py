"""The speed filter and the force of the vehicle estimator: what issue 16's car runs broke.

Hand-made frames (no simulator): each test sets up the one situation and checks the physics.
"""

from __future__ import annotations

import numpy as np
import pytest
from drive_helpers import PROFILE

from roadest_can.vehicle.estimator import VehicleEkfConfig, VehicleEstimator, VehicleInputs
from roadest_can.vehicle.profile import Wheel
from roadest_can.vehicle.road_class import RoadClass

RATE_HZ = 80.0


def test_braked_wheels_do_not_move_the_accelerometer_bias() -> None:
    # every wheel braked, slipping more and more behind the true speed (ABS on ice): the
    # accelerometer is right; its bias estimate must not take the wheels' drift
    est = VehicleEstimator(PROFILE)
    v = 20.0
    for k in range(int(2 * RATE_HZ)):  # cruise first: the bias settles at 0
        est.step(k / RATE_HZ, dict.fromkeys(Wheel, v), VehicleInputs(accel_m_s2=0.0))
    bias_before = est.bias_m_s2
    for k in range(int(2 * RATE_HZ)):
        t = 2.0 + k / RATE_HZ
        v_true = v - 3.0 * (t - 2.0)
        slip = -0.10 * min(1.0, (t - 2.0) / 0.5)
        wheels = dict.fromkeys(Wheel, v_true * (1 + slip))
        est.step(t, wheels, VehicleInputs(accel_m_s2=-3.0, brake_pressed=True))
    assert est.braking
    assert est.bias_m_s2 == pytest.approx(bias_before, abs=1e-9)


def test_speed_restarts_from_the_wheels_after_a_gate_lock_out() -> None:
    est = VehicleEstimator(PROFILE)
    for k in range(int(RATE_HZ)):
        est.step(k / RATE_HZ, dict.fromkeys(Wheel, 15.0), VehicleInputs(accel_m_s2=0.0))
    est.v_m_s += 2.0  # the speed drifted beyond the gate (as after a long ABS braking)
    t0 = 1.0
    for k in range(int(RATE_HZ)):
        est.step(t0 + k / RATE_HZ, dict.fromkeys(Wheel, 15.0), VehicleInputs(accel_m_s2=0.0))
    assert est.counters.speed_relocks == 1
    assert est.v_m_s == pytest.approx(15.0, abs=0.05)
    assert est.counters.innovation_rejects <= 2 * int(0.5 * RATE_HZ)  # both rear wheels, < 0.5 s


def test_drive_force_is_less_the_spin_up_of_the_driven_wheels() -> None:
    # the engine's force at the wheels while the front wheels spin up at 20 m/s^2 (a flare on
    # ice): the tyres carry F_drv - 2 J w' / r^2, which the force must show
    est = VehicleEstimator(PROFILE, VehicleEkfConfig(force_offset_tau_s=1e9))
    drive_n, w_dot = 1500.0, 20.0
    r = PROFILE.wheel_radius(Wheel.FL)
    for k in range(int(0.5 * RATE_HZ)):
        t = k / RATE_HZ
        wheels = {w: 15.0 + (w_dot * t if w.axle.value == "front" else 0.0) for w in Wheel}
        est.step(t, wheels, VehicleInputs(accel_m_s2=0.5, drive_force_n=drive_n))
    spin = 2 * PROFILE.wheel_inertia_kg_m2 * w_dot / r**2
    assert spin > 300.0
    assert est.force_n == pytest.approx(drive_n - spin, rel=0.03)


def test_ok_needs_excitation_that_supports_the_class_reported() -> None:
    est = VehicleEstimator(PROFILE)
    est.t_s = 10.0
    est.last_excited_s = 9.5
    est.excited_class = RoadClass.DRY
    grid = est._grid
    # the posterior moved to ice after the exciting update (cruise frames of the hold)
    weights = np.where(grid.classes.repeat(grid.shape[1] * grid.shape[2]) == 3, 1.0, 1e-9)
    grid.weights = weights / weights.sum()
    est._memo_values = {}
    assert est.road_class is RoadClass.ICE
    assert not est.excited(10.0)
    est.excited_class = RoadClass.ICE
    assert est.excited(10.0)
    assert not est.excited(12.0)  # the hold is over
