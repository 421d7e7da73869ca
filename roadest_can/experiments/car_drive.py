"""A small longitudinal car for checking the vehicle estimator (not the four-wheel ECU).

Quasi-static: the driven (or braked) wheels run at the LuGre steady-state slip that carries
their share of the force on road ``theta`` (eq. (6) with ``z' = 0``, solved by bisection), the
undriven wheels roll free; wheel speeds and the accelerometer get seeded white noise. Errors of
calibration are arguments: a force scale (the estimator's mass or drive force off), a slip
offset of the driven axle (radius error). Used by ``tests/vehicle`` and
``scripts/vehicle_sweep.py``; the four-wheel virtual ECU (``roadest-can ecu``) is the full plant.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterator
from dataclasses import dataclass

import numpy as np

from roadest_can.vehicle.profile import GRAVITY_M_S2, VehicleProfile, Wheel


@dataclass(frozen=True)
class DriveSample:
    t_s: float
    wheels_m_s: dict[Wheel, float]
    accel_m_s2: float
    brake_pressed: bool
    theta: float
    v_m_s: float


def steady_mu(profile: VehicleProfile, v_r: float, v_w: float, theta: float) -> float:
    """mu of the LuGre steady state at slip speed ``v_r`` and wheel speed ``v_w`` (m/s)."""
    t = profile.tyre
    a = math.sqrt(v_r * v_r + t.abs_eps_m_s**2)
    g = t.mu_c + (t.mu_s - t.mu_c) * math.exp(-math.sqrt(a / t.v_s))
    return t.sigma0 * v_r / (theta * t.sigma0 * a / g + t.kappa * abs(v_w) / t.L) + t.sigma2 * v_r


def slip_for(profile: VehicleProfile, mu: float, v: float, theta: float) -> float | None:
    """Slip (v_w - v)/v that carries ``mu`` at speed ``v``; None beyond the road's peak."""
    lo, hi = (0.0, 0.5) if mu >= 0 else (-0.5, 0.0)

    def f(s: float) -> float:
        return steady_mu(profile, v * s, v * (1 + s), theta) - mu

    if f(lo) * f(hi) > 0:
        return None
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        if f(lo) * f(mid) <= 0:
            hi = mid
        else:
            lo = mid
    return 0.5 * (lo + hi)


def drive(
    profile: VehicleProfile,
    accel_profile: Callable[[float], float],
    theta_profile: Callable[[float], float],
    duration_s: float,
    v0_m_s: float = 15.0,
    rate_hz: float = 80.0,
    seed: int = 0,
    wheel_noise_m_s: float = 0.02,
    accel_noise_m_s2: float = 0.05,
    slip_offset: float = 0.0,
) -> Iterator[DriveSample]:
    """Drive with the demanded acceleration ``accel_profile(t)`` (m/s^2) on ``theta_profile(t)``.

    The demand is limited to what the road carries (a traction or ABS controller at 90 % of
    the peak). Braking (demand below -0.5 m/s^2) uses all four wheels with a 68 % front share.
    """
    rng = np.random.default_rng(seed)
    dt = 1.0 / rate_hz
    v = v0_m_s
    m = profile.mass_kg
    driven = profile.driven_wheels()
    for k in range(int(duration_s * rate_hz)):
        t = k * dt
        theta = theta_profile(t)
        a_demand = accel_profile(t)
        resist = 0.5 * profile.air_density_kg_m3 * profile.drag_area_m2 * v * v
        resist += profile.rolling_resistance * m * GRAVITY_M_S2
        braking = a_demand < -0.5
        slips = dict.fromkeys(Wheel, 0.0)
        for _ in range(40):  # the demand, cut back until every wheel can carry its share
            force = m * a_demand + resist
            ok = True
            for w in Wheel:
                if braking:
                    share = 0.68 if w.axle.value == "front" else 0.32
                    f_w = force * share / 2.0
                elif w in driven:
                    f_w = force / len(driven)
                else:
                    f_w = 0.0
                load = profile.normal_load_n_at(w, a_demand)
                s = slip_for(profile, f_w / load, v, theta) if f_w != 0.0 else 0.0
                if s is None:
                    ok = False
                    break
                slips[w] = s
            if ok:
                break
            a_demand *= 0.9
        a = a_demand
        wheels = {}
        for w in Wheel:
            offset = slip_offset if w in driven else 0.0
            wheels[w] = v * (1.0 + slips[w] + offset) + float(rng.normal(0.0, wheel_noise_m_s))
        accel = a + float(rng.normal(0.0, accel_noise_m_s2))
        yield DriveSample(t, wheels, accel, braking, theta, v)
        v = max(v + a * dt, 0.0)
