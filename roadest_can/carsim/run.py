"""One car run: the plant, the road under each wheel and the controllers, stepped together.

:class:`CarRun` advances the :class:`~roadest_can.carsim.plant.CarPlant` by its step (0.5 ms)
with the controllers' outputs held over each control cycle (5 ms) and theta held over each step;
:meth:`CarRun.snapshot` gives what the sensors and the truth frames sample. The random draws
(radius errors; the sensors' noise is drawn by the bus writer) come from one seeded
:class:`numpy.random.SeedSequence`, spawned per purpose, so a run is a function of its seed.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from roadest_can.carsim.control import CONTROL_PERIOD_S, Actuation, Controllers, slip
from roadest_can.carsim.plant import WHEELS, CarPlant, car_params
from roadest_can.carsim.scenario import CarScenario
from roadest_can.vehicle.profile import Axle, VehicleProfile
from roadest_can.vehicle.road_class import RoadClass, classify_theta

PLANT_STEP_S = 5e-4  #: s (tests/carsim/test_plant.py: accuracy against Radau)
STEPS_PER_CONTROL = round(CONTROL_PERIOD_S / PLANT_STEP_S)
EXCITED_MU_FRACTION = 0.5  #: friction used / peak friction that counts as excited
RADIUS_ERROR_SPREAD = 0.01  #: +- fraction, when the scenario does not give the radius errors


@dataclass(frozen=True)
class Snapshot:
    """The car at one instant (SI units; per wheel in FL, FR, RL, RR order)."""

    t_s: float
    v_m_s: float
    x_m: float
    accel_m_s2: float
    omega_rad_s: tuple[float, ...]
    z_m: tuple[float, ...]
    theta: tuple[float, ...]
    grade_rad: float  #: road slope under the car, uphill > 0
    slip: tuple[float, ...]  #: true slip (true radii)
    normal_load_n: tuple[float, ...]
    tyre_force_n: tuple[float, ...]
    actuation: Actuation

    @property
    def theta_front(self) -> float:
        return self.theta[0]

    @property
    def theta_rear(self) -> float:
        return self.theta[2]


def seed_streams(seed: int) -> dict[str, np.random.Generator]:
    """Independent generators per purpose: ``radius``, ``sensors``, ``traffic``."""
    names = ("radius", "sensors", "traffic")
    children = np.random.SeedSequence(seed).spawn(len(names))
    return {n: np.random.default_rng(s) for n, s in zip(names, children, strict=True)}


class CarRun:
    def __init__(self, scenario: CarScenario, profile: VehicleProfile) -> None:
        self.scenario = scenario
        self.profile = profile
        self.rngs = seed_streams(scenario.seed)
        errors = scenario.sensors.radius_error
        if errors is None:
            draw = self.rngs["radius"].uniform(-RADIUS_ERROR_SPREAD, RADIUS_ERROR_SPREAD, 4)
            errors = tuple(float(e) for e in draw)
        self.radius_error = tuple(errors)
        self.params = car_params(profile, self.radius_error)
        self.nominal_radius_m = tuple(profile.wheel_radius(w) for w in WHEELS)
        self.plant = CarPlant(self.params, scenario.v0_m_s)
        self.controllers = Controllers(
            scenario, profile.mass_kg, self.nominal_radius_m, self.params.driven
        )
        #: m, where each wheel is behind the front axle
        self._offset_m = tuple(0.0 if w.axle is Axle.FRONT else profile.wheelbase_m for w in WHEELS)
        self._steps = 0
        self.actuation = self._control()

    @property
    def t_s(self) -> float:
        return self.plant.t_s

    def theta(self) -> tuple[float, ...]:
        road, t, x = self.scenario.road, self.plant.t_s, self.plant.x_m
        return tuple(road.theta_at(t, x - off) for off in self._offset_m)

    def sensor_wheel_speeds_m_s(self) -> list[float]:
        """What the ABS ECU computes: omega times the nominal radius (no noise)."""
        return [w * r for w, r in zip(self.plant.omega, self.nominal_radius_m, strict=True)]

    def _control(self) -> Actuation:
        p = self.plant
        rolling, drag = p.resistances(p.v)
        resist = rolling + drag + p.grade_force_n
        return self.controllers.update(p.t_s, p.v, self.sensor_wheel_speeds_m_s(), resist)

    def advance(self) -> None:
        """One plant step (and a control cycle when one is due)."""
        a = self.actuation
        road, plant = self.scenario.road, self.plant
        plant.set_grade(road.grade_rad_at(plant.t_s, plant.x_m - 0.5 * self.profile.wheelbase_m))
        plant.step(PLANT_STEP_S, a.drive_nm, a.brake_nm, self.theta())
        self._steps += 1
        if self._steps % STEPS_PER_CONTROL == 0:
            self.actuation = self._control()

    def snapshot(self) -> Snapshot:
        p = self.plant
        theta = self.theta()
        forces = p.current_forces(theta)
        true_speed = [w * r for w, r in zip(p.omega, self.params.radius_m, strict=True)]
        return Snapshot(
            t_s=p.t_s,
            v_m_s=p.v,
            x_m=p.x_m,
            accel_m_s2=forces.accel_m_s2,
            omega_rad_s=tuple(p.omega),
            z_m=tuple(p.z),
            theta=theta,
            grade_rad=p.grade_rad,
            slip=tuple(slip(w, p.v) for w in true_speed),
            normal_load_n=tuple(forces.normal_load_n),
            tyre_force_n=tuple(forces.tyre_force_n),
            actuation=self.actuation,
        )

    def road_class(self, theta: float) -> RoadClass:
        return classify_theta(theta, self.profile.tyre.mu_s)

    def mu_used(self, snap: Snapshot) -> float:
        """Friction used by the driven axle, ``|sum F| / sum Fn`` over its wheels."""
        fx = sum(f for f, d in zip(snap.tyre_force_n, self.params.driven, strict=True) if d)
        fn = sum(f for f, d in zip(snap.normal_load_n, self.params.driven, strict=True) if d)
        if snap.actuation.pedal_braking:  # braking: every wheel is excited
            fx, fn = sum(snap.tyre_force_n), sum(snap.normal_load_n)
        return abs(fx) / fn if fn > 0 else math.nan

    def excited(self, snap: Snapshot) -> bool:
        """The truth's excitation: ABS or TCS acting, or the tyres using at least
        :data:`EXCITED_MU_FRACTION` of the peak friction mu_s/theta under the driven axle."""
        a = snap.actuation
        if a.abs_active or a.tcs_active:
            return True
        theta = snap.theta_front if self.params.driven[0] else snap.theta_rear
        mu = self.mu_used(snap)
        return mu == mu and mu >= EXCITED_MU_FRACTION * self.profile.mu_max(theta)
