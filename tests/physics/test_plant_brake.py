"""The brake as Coulomb friction: lock, hold, release, standstill; and the plant's input checks."""

from __future__ import annotations

import math

import numpy as np
import pytest

from roadest_can.errors import InvalidInputError
from roadest_can.physics import lugre
from roadest_can.physics.params import load_vehicle_params
from roadest_can.physics.scenario import load_scenario
from roadest_can.physics.simulator import WheelPlant, simulate

P = load_vehicle_params()


def _run(plant: WheelPlant, phases: list[tuple[float, float]], theta: float = 1.0) -> np.ndarray:
    """Advance in 1 ms steps through (duration_s, torque_nm) phases.

    Rows: t, v, omega, z, locked, |r*F_w| (the tyre torque on the wheel: F of eq. (3), without
    its sigma2 term in eq. (7)'s wheel row unless ``sigma2_in_wheel_row``).
    """
    rows = []
    for duration_s, torque_nm in phases:
        for _ in range(round(duration_s * 1000)):
            plant.advance(1e-3, torque_nm, theta)
            v, omega, _ = plant.state
            wheel_force = plant.tyre_force_n
            if not P.sigma2_in_wheel_row:
                wheel_force -= P.Fn * P.sigma2 * lugre.slip_speed(v, omega, P)
            rows.append((plant.t_s, *plant.state, float(plant.locked), abs(P.r * wheel_force)))
    return np.array(rows)


def test_bare_equations_drive_a_braked_wheel_backwards() -> None:
    """Why the brake model exists: eq. (7) alone turns a -30 N m brake into reverse spin."""
    v, omega, z = 10.0, 40.0, 0.0
    for _ in range(2000):  # 1 s of explicit Euler at 0.5 ms, plenty for this slow motion
        dv, dw, dz = lugre.derivatives(v, omega, z, -30.0, 1.0, P)
        v, omega, z = v + 5e-4 * dv, omega + 5e-4 * dw, z + 5e-4 * dz
    assert omega < -50.0


def test_brake_spike_locks_the_wheel_which_holds_and_then_releases() -> None:
    plant = WheelPlant(P, 10.0, 10.0 / P.r)
    a = _run(plant, [(0.5, 0.0), (0.6, -30.0), (1.0, -5.0), (1.5, -0.5)])
    t, omega, locked, tyre_torque = a[:, 0], a[:, 2], a[:, 4] > 0, a[:, 5]
    assert omega.min() >= 0.0  # never backwards
    assert np.all(omega[locked] == 0.0)  # a locked wheel stands exactly still
    spike, hold, release = (t > 0.5) & (t <= 1.1), (t > 1.1) & (t <= 2.1), t > 2.1
    assert locked[spike][-1] and not locked[spike][0]  # -30 N m locks it within the spike
    assert locked[hold].all()  # the tyre carries < 5 N m: the brake holds the wheel
    assert tyre_torque[hold].max() < 5.0
    assert not locked[release].any()  # 0.5 N m cannot hold it: the tyre spins it up again
    assert np.all(np.diff(omega[release]) > 0.0)
    assert omega[-1] > 0.5 * a[-1, 1] / P.r


def test_release_inside_a_substep_is_located_independently_of_the_substep() -> None:
    """Lock with -30 N m, then hold with -2.6 N m: the locked tyre torque grows as the car slows
    (g -> mu_s) and exceeds 2.6 N m part-way through a substep; the bisection finds that instant."""
    results = []
    for max_substep_s in (5e-4, 5e-5):
        plant = WheelPlant(P, 10.0, 10.0 / P.r, max_substep_s=max_substep_s)
        results.append(_run(plant, [(0.6, -30.0), (3.0, -2.6)]))
    coarse, fine = results
    locked = coarse[:, 4] > 0
    released = np.flatnonzero(locked[:-1] & ~locked[1:])
    assert released.size == 1 and coarse[released[0], 0] > 0.7  # held a while, then released
    assert np.all(coarse[locked, 5] <= 2.6 + 1e-9)  # held only while the tyre torque <= brake
    np.testing.assert_array_equal(coarse[:, 4], fine[:, 4])  # same lock/release samples
    scale = np.abs(fine[:, 1:4]).max(axis=0)
    assert np.abs(coarse[:, 1:4] - fine[:, 1:4]).max(axis=0).max() / scale.min() < 1e-6


def test_a_wheel_turning_backwards_is_braked_towards_zero_too() -> None:
    """The brake opposes rotation either way: reversing at -5 m/s, -3 N m brings omega up to 0."""
    plant = WheelPlant(P, -5.0, -5.0 / P.r)
    a = _run(plant, [(6.0, -3.0)])
    assert a[:, 2].max() <= 0.0
    assert a[-1, 4] > 0 and a[-1, 2] == 0.0


def test_drive_torque_starts_a_car_from_rest() -> None:
    plant = WheelPlant(P, 0.0, 0.0)
    a = _run(plant, [(2.0, 1.0)])
    assert not (a[:, 4] > 0).any()
    assert a[-1, 1] > 0.5 and a[-1, 2] > 0.0


def test_brake_to_standstill_ends_at_rest_with_the_wheel_locked() -> None:
    sim = simulate(load_scenario("brake_to_standstill"), P)
    v, omega = sim.x[:, 0], sim.x[:, 1]
    assert omega.min() >= 0.0
    assert sim.locked[-1] and omega[-1] == 0.0
    assert abs(v[-1]) < 1e-3
    stop = np.flatnonzero(sim.locked)[0]
    assert 8.0 < sim.t_s[stop] < sim.scenario.duration_s - 2.0  # stopped, then stood 2 s and more
    assert sim.locked[stop:].all()  # stays locked once stopped
    # after the stop only the bristle spring relaxes: a small rebound, no rolling away
    assert v[stop:].min() > -0.05 and np.abs(v[-500:]).max() < 1e-3


@pytest.mark.parametrize(
    ("dt_s", "torque_nm", "theta"),
    [
        (-1e-3, -1.0, 1.0),
        (math.nan, -1.0, 1.0),
        (math.inf, -1.0, 1.0),
        (1e-3, math.nan, 1.0),
        (1e-3, -math.inf, 1.0),
        (1e-3, -1.0, 0.0),
        (1e-3, -1.0, math.nan),
    ],
)
def test_advance_rejects_bad_input_and_changes_nothing(
    dt_s: float, torque_nm: float, theta: float
) -> None:
    plant = WheelPlant(P, 20.0, 79.0, -1e-3)
    plant.advance(1e-3, -1.0, 1.0)
    before = (plant.state, plant.t_s, plant.tyre_force_n)
    with pytest.raises(InvalidInputError):
        plant.advance(dt_s, torque_nm, theta)
    assert (plant.state, plant.t_s, plant.tyre_force_n) == before


def test_zero_dt_changes_nothing_and_one_long_step_equals_many_short_ones() -> None:
    a = WheelPlant(P, 25.0, 99.0)
    assert a.advance(0.0, -1.0, 1.0) == (25.0, 99.0, 0.0) and a.t_s == 0.0
    b = WheelPlant(P, 25.0, 99.0)
    for _ in range(10):
        a.advance(1e-3, -1.5, 1.25)
    b.advance(1e-2, -1.5, 1.25)  # the same 0.5 ms substeps, so nearly the same arithmetic
    np.testing.assert_allclose(a.state, b.state, rtol=1e-12, atol=1e-15)
    assert a.t_s == pytest.approx(1e-2) and b.t_s == pytest.approx(1e-2)


def test_slip_sign_convention() -> None:
    assert WheelPlant(P, 20.0, 76.0).slip == pytest.approx((19.0 - 20.0) / 20.0)  # braking < 0
    assert WheelPlant(P, 20.0, 84.0).slip == pytest.approx((21.0 - 20.0) / 21.0)  # traction > 0
    assert WheelPlant(P, 0.0, 0.0).slip == 0.0
