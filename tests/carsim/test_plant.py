"""The car plant's physics: force balance, load transfer, friction limits, accuracy."""

from __future__ import annotations

import math

import pytest
from car_helpers import compact_suv
from scipy.integrate import solve_ivp

from roadest_can.carsim.plant import WHEELS, CarPlant, car_params
from roadest_can.vehicle.profile import GRAVITY_M_S2

DRY = [1.0] * 4


def test_steady_cruise_tyre_forces_balance_drag_and_rolling_resistance() -> None:
    suv = compact_suv()
    v0 = 25.0
    plant = CarPlant(car_params(suv), v0)
    # the resistances from the profile's own figures, not the plant's code
    drag_n = 0.5 * suv.air_density_kg_m3 * suv.drag_area_m2 * v0 * v0
    roll_n = suv.rolling_resistance * suv.mass_kg * GRAVITY_M_S2
    torque = (drag_n + roll_n) * suv.wheel_radius_m.fl / 2.0  # front-wheel drive
    for _ in range(4000):  # 2 s: the tyres settle
        plant.step(5e-4, [torque, torque, 0.0, 0.0], [0.0] * 4, DRY)
    forces = plant.current_forces(DRY)
    assert abs(plant.v - v0) < 0.01
    assert abs(forces.accel_m_s2) < 2e-3
    assert sum(forces.tyre_force_n) == pytest.approx(drag_n + roll_n, rel=0.01)
    assert forces.drag_n == pytest.approx(drag_n, rel=1e-3)
    assert forces.rolling_n == pytest.approx(roll_n, rel=1e-3)
    # undriven wheels roll free, driven ones carry the force with a small positive slip
    assert abs(forces.tyre_force_n[2]) < 1.0
    slip_front = (plant.omega[0] * plant.p.radius_m[0] - plant.v) / plant.v
    assert 0 < slip_front < 0.01


@pytest.mark.parametrize(
    ("drive", "brake"),
    [([1500.0, 1500.0, 0.0, 0.0], [0.0] * 4), ([0.0] * 4, [1200.0, 1200.0, 500.0, 500.0])],
)
def test_load_transfer_sums_to_weight_and_follows_the_profile(
    drive: list[float], brake: list[float]
) -> None:
    suv = compact_suv()
    plant = CarPlant(car_params(suv), 20.0)
    for _ in range(600):
        plant.step(5e-4, drive, brake, DRY)
    forces = plant.current_forces(DRY)
    assert sum(forces.normal_load_n) == pytest.approx(suv.mass_kg * GRAVITY_M_S2, rel=1e-12)
    for i, wheel in enumerate(WHEELS):
        expected = suv.normal_load_n_at(wheel, forces.accel_m_s2)
        assert forces.normal_load_n[i] == pytest.approx(expected, rel=1e-9)
    front = forces.normal_load_n[0] - suv.static_normal_load_n(WHEELS[0])
    # speeding up unloads the front axle, braking loads it
    assert (front < 0) == (forces.accel_m_s2 > 0)
    assert abs(front) > 100.0


@pytest.mark.parametrize("theta", [1.0, 1.6, 3.0, 8.0])
def test_braking_deceleration_is_bounded_by_mu_g(theta: float) -> None:
    """Brake torques far above what any road carries: once the bristles have settled the
    deceleration never exceeds the peak friction mu_max = mu_s/theta times g, plus the viscous
    term sigma2 |v_r| of eq. (3) (0.045 at 25 m/s of sliding) and the resistances; the wheels
    lock. (In the first ~20 ms the bristle damping sigma1 z' of the LuGre model gives a short
    force peak above the friction limit: a property of the model, not of the integration.)"""
    suv = compact_suv()
    plant = CarPlant(car_params(suv), 25.0)
    mu_max = suv.mu_max(theta)
    worst, settle_steps = 0.0, 100  # 50 ms
    for k in range(3000):
        plant.step(5e-4, [0.0] * 4, [4000.0, 4000.0, 2500.0, 2500.0], [theta] * 4)
        forces = plant.current_forces([theta] * 4)
        if k >= settle_steps:
            worst = max(worst, -forces.accel_m_s2)
    resist = (forces.drag_n + forces.rolling_n) / suv.mass_kg
    viscous = suv.tyre.sigma2 * 25.0
    assert all(plant.locked)
    assert worst <= (mu_max + viscous) * GRAVITY_M_S2 + resist + 0.05
    # sliding on the road it still decelerates with the sliding friction, about mu_c / theta
    assert -forces.accel_m_s2 > 0.6 * suv.tyre.mu_c / theta * GRAVITY_M_S2


def test_rosenbrock_step_against_radau() -> None:
    """Constant inputs, no lock: the 0.5 ms ROS2 steps against scipy's Radau at rtol 1e-10."""
    suv = compact_suv()
    params = car_params(suv, [0.01, -0.01, 0.005, 0.0])
    drive, brake, theta = [0.0] * 4, [1500.0, 1500.0, 700.0, 700.0], [4.0] * 4
    plant = CarPlant(params, 20.0)

    def rhs(_t: float, y: list[float]) -> list[float]:
        signed = [b if w > 0 else -b for b, w in zip(brake, y[1:5], strict=True)]
        return plant._rhs(list(y), drive, signed, theta, jac=False)[0]

    ref = solve_ivp(rhs, (0.0, 0.03), plant.state, method="Radau", rtol=1e-10, atol=1e-12)
    for _ in range(60):
        plant.step(5e-4, drive, brake, theta)
    y = plant.state
    assert abs(y[0] - ref.y[0, -1]) < 1e-4  # v, m/s
    for i in range(1, 5):  # omega: in 30 ms the wheels lose 40 rad/s
        assert abs(y[i] - ref.y[i, -1]) < 0.05
    for i in range(5, 9):  # z
        assert abs(y[i] - ref.y[i, -1]) < 1e-7


def test_a_locked_wheel_releases_when_the_brake_lets_go() -> None:
    suv = compact_suv()
    plant = CarPlant(car_params(suv), 15.0)
    for _ in range(600):
        plant.step(5e-4, [0.0] * 4, [5000.0] * 4, [3.0] * 4)
    assert all(plant.locked)
    for _ in range(600):
        plant.step(5e-4, [0.0] * 4, [0.0] * 4, [3.0] * 4)
    assert not any(plant.locked)
    assert all(math.isclose(w * r, plant.v, rel_tol=0.02) for w, r in
               zip(plant.omega, plant.p.radius_m, strict=True))  # fmt: skip


def test_on_a_grade_the_weight_joins_the_resistances() -> None:
    """Steady cruise up a 6 % grade: the tyres carry drag, rolling resistance and m g sin(alpha);
    the loads sum to m g cos(alpha) and shift to the rear axle."""
    suv = compact_suv()
    v0, alpha = 20.0, math.atan(0.06)
    plant = CarPlant(car_params(suv), v0)
    plant.set_grade(alpha)
    weight = suv.mass_kg * GRAVITY_M_S2
    need = (
        0.5 * suv.air_density_kg_m3 * suv.drag_area_m2 * v0 * v0
        + suv.rolling_resistance * weight * math.cos(alpha)
        + weight * math.sin(alpha)
    )
    torque = need * suv.wheel_radius_m.fl / 2.0
    for _ in range(4000):
        plant.step(5e-4, [torque, torque, 0.0, 0.0], [0.0] * 4, DRY)
    forces = plant.current_forces(DRY)
    assert abs(forces.accel_m_s2) < 5e-3 and abs(plant.v - v0) < 0.02
    assert sum(forces.tyre_force_n) == pytest.approx(need, rel=0.01)
    assert forces.grade_n == pytest.approx(weight * math.sin(alpha))
    assert sum(forces.normal_load_n) == pytest.approx(weight * math.cos(alpha), rel=1e-12)
    rear_gain = forces.normal_load_n[2] - suv.static_normal_load_n(WHEELS[2]) * math.cos(alpha)
    assert rear_gain == pytest.approx(
        0.5 * weight * math.sin(alpha) * suv.cg_height_m / suv.wheelbase_m, rel=0.02
    )
