"""ABS and traction control keep the slip in their bands; the driver's phases."""

from __future__ import annotations

from car_helpers import car_scenario, compact_suv

from roadest_can.carsim.run import CarRun
from roadest_can.vehicle.profile import GRAVITY_M_S2


def _run(seconds: float, **overrides: object) -> tuple[CarRun, list]:
    suv = compact_suv()
    run = CarRun(car_scenario(**overrides), suv)
    snaps = []
    for k in range(int(seconds / 5e-4)):
        if k % 10 == 0:
            snaps.append(run.snapshot())
        run.advance()
    return run, snaps


def test_abs_keeps_slip_in_its_band_on_ice() -> None:
    suv = compact_suv()
    theta = 8.0
    run, snaps = _run(
        2.5, v0_m_s=20.0, duration_s=2.5, road={"theta": {"start": theta}},
        driver=[{"action": "brake", "for_s": 2.5, "decel_m_s2": 6.0}],
    )  # fmt: skip
    band = run.scenario.abs.release_slip
    settled = [s for s in snaps if s.t_s > 0.3]
    assert all(s.actuation.abs_active for s in settled)
    # ABS acts on the slip it sees (nominal radii, +-1 % here): the true slip stays within a few
    # per cent of its release threshold and the wheels never lock
    worst = min(min(s.slip) for s in settled)
    assert -band - 0.1 < worst < -0.05
    assert max(max(s.slip) for s in settled) < 0.02
    assert not any(run.plant.locked)
    decel = (settled[0].v_m_s - settled[-1].v_m_s) / (settled[-1].t_s - settled[0].t_s)
    mu_g = suv.mu_max(theta) * GRAVITY_M_S2
    assert 0.7 * mu_g < decel < mu_g + 0.2


def test_without_abs_the_same_brake_locks_the_wheels() -> None:
    run, _ = _run(
        1.0, v0_m_s=20.0, duration_s=1.0, road={"theta": {"start": 8.0}},
        driver=[{"action": "brake", "for_s": 1.0, "decel_m_s2": 6.0}], abs={"enabled": False},
    )  # fmt: skip
    assert all(run.plant.locked)


def test_traction_control_bounds_driven_slip_on_ice() -> None:
    run, snaps = _run(
        3.0, v0_m_s=5.0, duration_s=3.0, road={"theta": {"start": 8.0}},
        driver=[{"action": "accelerate", "for_s": 3.0, "accel_m_s2": 2.0}],
    )  # fmt: skip
    settled = [s for s in snaps if s.t_s > 1.0]
    assert all(s.actuation.tcs_active for s in settled)
    target = run.scenario.tcs.target_slip
    assert max(max(s.slip[:2]) for s in settled) < target + 0.03
    # the car still speeds up with what the ice gives
    assert settled[-1].v_m_s > settled[0].v_m_s + 0.5


def test_driver_phases_accelerate_cruise_brake() -> None:
    _, snaps = _run(
        9.0, v0_m_s=10.0, duration_s=9.0,
        driver=[
            {"action": "accelerate", "for_s": 3.0, "accel_m_s2": 2.0},
            {"action": "cruise", "for_s": 3.0, "speed_kmh": 54.0},
            {"action": "brake", "for_s": 3.0, "decel_m_s2": 3.0},
        ],
    )  # fmt: skip
    by_t = {round(s.t_s, 2): s for s in snaps}
    assert 1.6 < by_t[2.0].accel_m_s2 < 2.2  # the pedal's demand, less the engine lag
    assert abs(by_t[5.9].v_m_s - 15.0) < 0.5  # held near 54 km/h
    assert 2.5 < -by_t[8.0].accel_m_s2 < 3.3
    assert by_t[8.0].actuation.pedal_braking and not by_t[8.0].actuation.abs_active


def test_the_rear_axle_meets_a_surface_change_a_wheelbase_later() -> None:
    suv = compact_suv()
    run = CarRun(car_scenario(
        v0_m_s=20.0, road={"along": "distance", "theta": {"start": 1.0, "changes": [
            {"at": 5.0, "to": 3.0}]}},
    ), suv)  # fmt: skip
    front_at = rear_at = None
    while rear_at is None:
        run.advance()
        theta = run.theta()
        if front_at is None and theta[0] == 3.0:
            front_at = run.plant.x_m
        if theta[2] == 3.0 and theta[3] == 3.0:
            rear_at = run.plant.x_m
    assert front_at is not None and abs(front_at - 5.0) < 0.02  # one 0.5 ms step is 1 cm
    assert abs(rear_at - front_at - suv.wheelbase_m) < 0.02
    # along time, every wheel at once
    timed = CarRun(car_scenario(road={"along": "time", "theta": {"start": 1.0, "changes": [
        {"at": 0.01, "to": 2.0}]}}), suv)  # fmt: skip
    for _ in range(21):
        timed.advance()
    assert timed.theta() == (2.0, 2.0, 2.0, 2.0)
