"""The car's controllers: the driver's pedals, engine and brake actuators, ABS and traction control.

They run every :data:`CONTROL_PERIOD_S` (an ABS ECU's cycle) on what the car's ECUs would see:
wheel speeds with the nominal radius (so the per-wheel radius errors are in the slip they see)
and, a simplification, the true body speed as the ABS reference speed.

- **Driver** (one phase at a time): a demanded acceleration ``a_d`` (accelerate: the phase's
  value plus its sine; cruise: ``k (v_set - v)`` clipped to +-2 m/s^2; brake: ``-decel``; coast:
  none). The pedal asks for the force ``m a_d + F_roll + F_drag`` (a driver who knows the car on a
  dry road): positive is drive force, negative is brake.
- **Engine**: a first-order lag to the drive force, limited by the force and power at the wheels,
  split equally between the driven wheels (an open differential).
- **Brakes**: master-cylinder pressure with a first-order lag to the pedal's demand; wheel ``i``
  gets ``gain_axle * p_i``; ``p_i`` is the master pressure unless ABS modulates it.
- **ABS** per wheel (above ``min_speed``): slip below ``-release_slip`` dumps the wheel's pressure
  at ``dump_bar_s``; once the slip is back above ``-reapply_slip`` it builds again at
  ``reapply_bar_s`` up to the master pressure.
- **Traction control**: the largest driven-wheel slip above ``target_slip`` lowers a drive force
  limit at ``gain * (slip - target)`` N/s (below it, the limit recovers at ``recover_fraction``
  of that law); the engine's force is cut to the limit at once (spark retard), and the limit is
  lifted once the engine gives less than it.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

from roadest_can.carsim.plant import WHEELS
from roadest_can.carsim.scenario import AbsConfig, Action, Actuators, CarScenario, TcsConfig
from roadest_can.vehicle.profile import Axle

CONTROL_PERIOD_S = 0.005  #: s, ABS ECU cycle (and the driver's and engine's update)
SLIP_SPEED_FLOOR_M_S = 1.0  #: m/s, slip denominators never below this
CRUISE_ACCEL_LIMIT_M_S2 = 2.0  #: m/s^2, what the speed controller asks at most


def slip(wheel_speed_m_s: float, v_m_s: float) -> float:
    """Longitudinal slip ``(v_wheel - v) / max(v, floor)``: < 0 braking, > 0 driving."""
    return (wheel_speed_m_s - v_m_s) / max(v_m_s, SLIP_SPEED_FLOOR_M_S)


def demanded_accel(scenario: CarScenario, t_s: float, v_m_s: float, gain_1_s: float) -> float:
    """The driver's demanded acceleration at ``t_s`` (m/s^2); NaN when coasting."""
    phase = scenario.phase_at(t_s)
    action = Action(phase.action)
    sine = phase.sine_m_s2 * math.sin(2.0 * math.pi * phase.sine_hz * t_s)
    if action is Action.ACCELERATE:
        assert phase.accel_m_s2 is not None
        return phase.accel_m_s2 + sine
    if action is Action.CRUISE:
        assert phase.speed_kmh is not None
        err = phase.speed_kmh / 3.6 - v_m_s
        demand = max(-CRUISE_ACCEL_LIMIT_M_S2, min(CRUISE_ACCEL_LIMIT_M_S2, gain_1_s * err))
        return demand + sine
    if action is Action.BRAKE:
        assert phase.decel_m_s2 is not None
        return -phase.decel_m_s2
    return math.nan


@dataclass
class Actuation:
    """The controllers' output, held until the next control cycle."""

    drive_nm: list[float]  #: per wheel
    brake_nm: list[float]  #: per wheel, >= 0
    drive_force_n: float  #: engine force at the wheels (what FDRV reports)
    master_bar: float  #: master-cylinder pressure (BRAKE_MODULE)
    wheel_bar: list[float]  #: per wheel
    pedal_braking: bool  #: the driver presses the brake pedal
    abs_active: bool
    tcs_active: bool


class Controllers:
    """Driver, engine, brakes, ABS and TCS (module doc); :meth:`update` every control cycle."""

    def __init__(
        self,
        scenario: CarScenario,
        mass_kg: float,
        nominal_radius_m: Sequence[float],
        driven: Sequence[bool],
    ) -> None:
        self.scenario = scenario
        self.act: Actuators = scenario.actuators
        self.abs: AbsConfig = scenario.abs
        self.tcs: TcsConfig = scenario.tcs
        self.mass_kg = mass_kg
        self.r_nom = list(nominal_radius_m)
        self.driven = list(driven)
        self.n_driven = sum(driven)
        self.gain = [
            self.act.brake_gain_front_nm_bar
            if w.axle is Axle.FRONT
            else self.act.brake_gain_rear_nm_bar
            for w in WHEELS
        ]
        #: N of brake force per bar of master pressure (all wheels, nominal radii)
        self.n_per_bar = sum(g / r for g, r in zip(self.gain, self.r_nom, strict=True))
        self.force_n = 0.0  # engine force at the wheels (lagged)
        self.master_bar = 0.0
        self.wheel_bar = [0.0] * 4
        self.abs_release = [False] * 4
        self.abs_modulating = [False] * 4
        self.tcs_limit_n = math.inf

    def update(
        self, t_s: float, v_m_s: float, wheel_speed_m_s: Sequence[float], resist_n: float
    ) -> Actuation:
        dt = CONTROL_PERIOD_S
        act = self.act
        a_d = demanded_accel(self.scenario, t_s, v_m_s, act.cruise_gain_1_s)
        pedal_n = 0.0 if math.isnan(a_d) else self.mass_kg * a_d + resist_n
        coasting = math.isnan(a_d)
        # engine
        want_n = 0.0 if coasting else max(pedal_n, 0.0)
        want_n = min(want_n, act.max_drive_force_n, act.max_power_w / max(v_m_s, 1.0))
        slips = [slip(w, v_m_s) for w in wheel_speed_m_s]
        self.force_n += (want_n - self.force_n) * (1.0 - math.exp(-dt / act.engine_lag_s))
        # traction control cuts the engine's force at once (spark retard, not the throttle)
        tcs_active = self._traction(self.force_n, slips, dt)
        self.force_n = min(self.force_n, self.tcs_limit_n)
        per_wheel_n = self.force_n / self.n_driven
        drive = [
            per_wheel_n * r if d else 0.0 for r, d in zip(self.r_nom, self.driven, strict=True)
        ]
        # brakes
        braking = not coasting and pedal_n < 0.0
        want_bar = min(-pedal_n / self.n_per_bar, act.max_pressure_bar) if braking else 0.0
        self.master_bar += (want_bar - self.master_bar) * (1.0 - math.exp(-dt / act.brake_lag_s))
        abs_active = self._abs(v_m_s, slips, dt)
        brake = [g * p for g, p in zip(self.gain, self.wheel_bar, strict=True)]
        return Actuation(
            drive,
            brake,
            self.force_n,
            self.master_bar,
            list(self.wheel_bar),
            braking,
            abs_active,
            tcs_active,
        )

    def _abs(self, v_m_s: float, slips: Sequence[float], dt: float) -> bool:
        cfg = self.abs
        for i in range(4):
            if not cfg.enabled or v_m_s < cfg.min_speed_m_s:
                self.abs_release[i] = self.abs_modulating[i] = False
                self.wheel_bar[i] = self.master_bar
                continue
            if slips[i] < -cfg.release_slip:
                self.abs_release[i] = self.abs_modulating[i] = True
            elif self.abs_release[i] and slips[i] > -cfg.reapply_slip:
                self.abs_release[i] = False
            if self.abs_release[i]:
                self.wheel_bar[i] = max(0.0, self.wheel_bar[i] - cfg.dump_bar_s * dt)
            elif self.abs_modulating[i]:
                self.wheel_bar[i] = min(self.master_bar, self.wheel_bar[i] + cfg.reapply_bar_s * dt)
                if self.wheel_bar[i] >= self.master_bar:
                    self.abs_modulating[i] = False
            else:
                self.wheel_bar[i] = self.master_bar
        return any(self.abs_modulating)

    def _traction(self, want_n: float, slips: Sequence[float], dt: float) -> bool:
        cfg = self.tcs
        if not cfg.enabled:
            return False
        worst = max(s for s, d in zip(slips, self.driven, strict=True) if d)
        excess = worst - cfg.target_slip
        if math.isinf(self.tcs_limit_n):
            if excess <= 0:
                return False
            self.tcs_limit_n = self.force_n
        rate = cfg.gain_n_s * excess if excess > 0 else cfg.recover_fraction * cfg.gain_n_s * excess
        self.tcs_limit_n = max(0.0, self.tcs_limit_n - rate * dt)
        if self.tcs_limit_n >= want_n:
            self.tcs_limit_n = math.inf
            return False
        return True
