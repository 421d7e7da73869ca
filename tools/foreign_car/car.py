"""The car: a front-wheel-drive compact SUV, its driver, engine, brakes, ABS and traction control.

Straight line, four wheels, SI units. Per wheel ``i`` (FL, FR, RL, RR):

    u_i' = (r_i w_i - v) - |v| u_i / sigma_x        transient slip (relaxation length sigma_x,
    k_i  = u_i / sigma_x                             Pacejka ch. 7: the contact patch's deflection)
    J w_i' = T_drive,i - T_brake,i - r_i Fx_i,       Fx_i = Fz_i * MagicFormula(k_i, Fz_i / Fz0)
    m v' = sum Fx_i - rho CdA v|v| / 2 - f_r m g cos(a) - m g sin(a)

integrated by classical RK4 at 1 ms (the slip mode of a wheel is an oscillator of about 40 Hz,
damped by |v| / sigma_x). The loads follow the body's acceleration through a first-order pitch
lag: ``Fz_front = (m g b / l - dFz) / 2``, ``dFz' = (m a h / l - dFz) / tau_pitch``. The
controllers run every 5 ms on what the car's ECUs see (wheel speeds with the ABS's nominal
radius, the accelerometer): ABS with a reference speed estimated from the fastest wheel and the
measured deceleration, a dump / hold / build cycle per wheel; traction control on the front
wheels' slip against the rear (undriven) wheels, cutting the engine's force.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from foreign_car.tyre import Surface

GRAVITY = 9.81  # m/s^2
WHEELS = ("FL", "FR", "RL", "RR")


@dataclass(frozen=True)
class CarParams:
    """The simulated car: within a few per cent of configs/vehicles/compact_suv.yaml, on purpose
    not equal to it (the estimator believes the profile)."""

    mass_kg: float = 1790.0  #: the profile's 1,735 kg + a passenger and luggage (+3 %)
    wheelbase_m: float = 2.69
    front_share: float = 0.60  #: static share of the weight on the front axle
    cg_height_m: float = 0.62
    #: m, mean true rolling radius (the profile says 0.353); each wheel +-0.5 % from the seed
    radius_m: float = 0.347
    radius_spread: float = 0.005
    #: m, the radius the ABS ECU converts with (its km/h read 0.4 % fast on average)
    abs_radius_m: float = 0.3485
    wheel_inertia_kg_m2: float = 1.1
    drag_area_m2: float = 0.83
    air_density_kg_m3: float = 1.2
    rolling_resistance: float = 0.011
    relaxation_length_m: float = 0.35
    load_sensitivity: float = 0.08  #: D falls 8 % per 100 % more load
    pitch_tau_s: float = 0.08
    #: rad of nose-down pitch per m/s^2 of deceleration (the accelerometer tilts with the body)
    pitch_per_m_s2: float = 0.003
    engine_max_force_n: float = 6500.0
    engine_max_power_w: float = 140e3
    engine_tau_up_s: float = 0.12
    engine_tau_down_s: float = 0.03
    brake_gain_front_nm_bar: float = 23.0
    brake_gain_rear_nm_bar: float = 12.0
    brake_tau_s: float = 0.04
    brake_max_bar: float = 160.0
    abs_dump_slip: float = -0.10
    abs_hold_slip: float = -0.05
    abs_dump_bar_s: float = 1200.0
    abs_build_bar_s: float = 350.0
    tcs_slip: float = 0.08
    tcs_release_slip: float = 0.05
    # sensors
    wheel_noise_kmh: float = 0.04
    accel_noise_m_s2: float = 0.05
    accel_bias_m_s2: float = 0.08
    accel_cutoff_hz: float = 20.0
    #: the engine ECU's drive force FDRV: gain and bias against the true engine force
    fdrv_gain: float = 1.03
    fdrv_bias_n: float = 120.0


@dataclass(frozen=True)
class Phase:
    """One phase of the driver: ``cruise`` (value: set speed m/s), ``accel`` (m/s^2),
    ``brake`` (deceleration m/s^2) or ``coast``."""

    kind: str
    value: float
    duration_s: float


@dataclass(frozen=True)
class Cycle:
    """A drive: the phases, the road (surface from a distance on), optionally a grade (%)."""

    name: str
    start_speed_m_s: float
    phases: tuple[Phase, ...]
    road: tuple[tuple[float, str], ...]  #: (from x m, surface name), ascending
    grade: tuple[tuple[float, float], ...] = ((0.0, 0.0),)  #: (from x m, grade %)

    @property
    def duration_s(self) -> float:
        return sum(p.duration_s for p in self.phases)


@dataclass
class State:
    """What the bus and the truth need at one instant (updated in place every step)."""

    t_s: float = 0.0
    x_m: float = 0.0
    v_m_s: float = 0.0
    accel_m_s2: float = 0.0  #: the body's true acceleration v'
    accel_meas_m_s2: float = 0.0  #: what the accelerometer reads (filtered, noise, bias)
    angle_rad: list[float] = field(default_factory=lambda: [0.0] * 4)
    omega_rad_s: list[float] = field(default_factory=lambda: [0.0] * 4)
    slip: list[float] = field(default_factory=lambda: [0.0] * 4)
    fx_n: list[float] = field(default_factory=lambda: [0.0] * 4)
    fz_n: list[float] = field(default_factory=lambda: [0.0] * 4)
    engine_force_n: float = 0.0
    master_bar: float = 0.0
    pedal: bool = False
    abs_active: bool = False
    tcs_active: bool = False
    mu_front: float = 1.0  #: the true mu_max under the front axle
    mu_rear: float = 1.0
    excited: bool = False  #: ABS or TCS acting, or the tyres using half of mu_max or more


def _lookup(table: tuple[tuple[float, object], ...], x: float) -> object:
    value = table[0][1]
    for start, v in table:
        if x >= start:
            value = v
    return value


class Car:
    """Plant and controllers; :meth:`run` steps them and calls ``emit(state)`` every step."""

    def __init__(
        self,
        params: CarParams,
        surfaces: dict[str, Surface],
        cycle: Cycle,
        rng: np.random.Generator,
    ) -> None:
        self.p = params
        self.surfaces = surfaces
        self.cycle = cycle
        self.rng = rng
        spread = rng.uniform(-params.radius_spread, params.radius_spread, 4)
        self.radius = [params.radius_m * (1.0 + float(s)) for s in spread]
        mg = params.mass_kg * GRAVITY
        self.fz0 = [mg * params.front_share / 2] * 2 + [mg * (1 - params.front_share) / 2] * 2
        self.fz_nominal = mg / 4.0
        self.s = State(v_m_s=cycle.start_speed_m_s)
        self.s.omega_rad_s = [cycle.start_speed_m_s / r for r in self.radius]
        self.s.fz_n = list(self.fz0)
        self.u = [0.0] * 4  # contact deflections, m
        self.dfz = 0.0  # N, load moved from the front axle to the rear
        self.pitch = 0.0  # rad, nose down > 0
        self.brake_bar = [0.0] * 4
        self.abs_cmd_bar = [0.0] * 4
        self.abs_engaged = [False] * 4
        self.tcs_limit_n = params.engine_max_force_n
        self.driver_i_n = 0.0
        self.v_ref = cycle.start_speed_m_s
        self.engine_cmd_n = 0.0
        self.accel_filtered = 0.0
        self.drive_torque = [0.0] * 4
        self.brake_torque = [0.0] * 4

    # ------------------------------------------------------------------ plant
    def _surface(self, x_m: float) -> Surface:
        return self.surfaces[str(_lookup(self.cycle.road, x_m))]

    def _grade(self, x_m: float) -> float:
        return math.atan(float(_lookup(self.cycle.grade, x_m)) / 100.0)  # type: ignore[arg-type]

    def _deriv(
        self, y: list[float], surf: list[Surface], alpha: float
    ) -> tuple[list[float], list[float]]:
        p = self.p
        v = y[0]
        dy = [0.0] * 9
        fx = [0.0] * 4
        total = 0.0
        for i in range(4):
            omega, u = y[1 + i], y[5 + i]
            slip = u / p.relaxation_length_m
            fz = self.s.fz_n[i]
            f = fz * surf[i].force_coefficient(slip, fz / self.fz_nominal, p.load_sensitivity)
            fx[i] = f
            total += f
            dy[1 + i] = (self.drive_torque[i] - self.brake_torque[i] - self.radius[i] * f) / (
                p.wheel_inertia_kg_m2
            )
            dy[5 + i] = (self.radius[i] * omega - v) - abs(v) * u / p.relaxation_length_m
        drag = 0.5 * p.air_density_kg_m3 * p.drag_area_m2 * v * abs(v)
        roll = p.rolling_resistance * p.mass_kg * GRAVITY * math.cos(alpha)
        dy[0] = (total - drag - roll - p.mass_kg * GRAVITY * math.sin(alpha)) / p.mass_kg
        return dy, fx

    def _plant_step(self, dt: float) -> None:
        p, s = self.p, self.s
        l_front = p.wheelbase_m * (1.0 - p.front_share)  # cg to the front axle
        x_front = s.x_m + l_front
        x_rear = x_front - p.wheelbase_m
        front, rear = self._surface(x_front), self._surface(x_rear)
        surf = [front, front, rear, rear]
        s.mu_front, s.mu_rear = front.mu_max, rear.mu_max
        alpha = self._grade(s.x_m)
        # brake torques from the wheel pressures (a torque opposing the rotation)
        for i in range(4):
            gain = p.brake_gain_front_nm_bar if i < 2 else p.brake_gain_rear_nm_bar
            self.brake_bar[i] += (self.abs_cmd_bar[i] - self.brake_bar[i]) * dt / p.brake_tau_s
            self.brake_torque[i] = (
                gain * max(self.brake_bar[i], 0.0) if s.omega_rad_s[i] > 0 else 0.0
            )
        y0 = [s.v_m_s, *s.omega_rad_s, *self.u]
        k1, fx = self._deriv(y0, surf, alpha)
        y1 = [a + 0.5 * dt * b for a, b in zip(y0, k1, strict=True)]
        k2, _ = self._deriv(y1, surf, alpha)
        y2 = [a + 0.5 * dt * b for a, b in zip(y0, k2, strict=True)]
        k3, _ = self._deriv(y2, surf, alpha)
        y3 = [a + dt * b for a, b in zip(y0, k3, strict=True)]
        k4, _ = self._deriv(y3, surf, alpha)
        y = [a + dt / 6.0 * (b + 2 * c + 2 * d + e)
             for a, b, c, d, e in zip(y0, k1, k2, k3, k4, strict=True)]  # fmt: skip
        s.accel_m_s2 = (y[0] - s.v_m_s) / dt
        s.x_m += 0.5 * (y[0] + s.v_m_s) * dt
        s.v_m_s = y[0]
        for i in range(4):
            omega = max(y[1 + i], 0.0)  # a brake does not turn a wheel backwards
            s.angle_rad[i] += 0.5 * (omega + s.omega_rad_s[i]) * dt
            s.omega_rad_s[i] = omega
            self.u[i] = y[5 + i]
            s.slip[i] = (self.radius[i] * omega - s.v_m_s) / max(abs(s.v_m_s), 1.0)
        _, s.fx_n = self._deriv(y, surf, alpha)
        # load transfer with the pitch lag; the accelerometer pitches with the body
        target = p.mass_kg * s.accel_m_s2 * p.cg_height_m / p.wheelbase_m
        self.dfz += (target - self.dfz) * dt / p.pitch_tau_s
        mg = p.mass_kg * GRAVITY * math.cos(alpha)
        s.fz_n = [(mg * p.front_share - self.dfz) / 2] * 2 + [
            (mg * (1 - p.front_share) + self.dfz) / 2
        ] * 2
        self.pitch += (-p.pitch_per_m_s2 * s.accel_m_s2 - self.pitch) * dt / p.pitch_tau_s
        specific = s.accel_m_s2 + GRAVITY * math.sin(alpha)  # what an accelerometer feels
        sensed = specific * math.cos(self.pitch) - GRAVITY * math.sin(self.pitch)
        tau = 1.0 / (2 * math.pi * p.accel_cutoff_hz)
        self.accel_filtered += (sensed - self.accel_filtered) * dt / tau
        s.accel_meas_m_s2 = self.accel_filtered + p.accel_bias_m_s2
        # engine (the force at the wheels; equal torque on the front wheels: open differential)
        tau_e = p.engine_tau_up_s if self.engine_cmd_n > s.engine_force_n else p.engine_tau_down_s
        s.engine_force_n += (self.engine_cmd_n - s.engine_force_n) * dt / tau_e
        half = s.engine_force_n / 2.0
        self.drive_torque = [half * self.radius[0], half * self.radius[1], 0.0, 0.0]

    # ------------------------------------------------------------------ controllers
    def _control(self, phase: Phase, dt: float, accel_noisy: float) -> None:
        p, s = self.p, self.s
        v = s.v_m_s
        if phase.kind == "cruise":
            a_cmd = max(-1.0, min(1.0, 0.4 * (phase.value - v)))
        elif phase.kind == "accel":
            a_cmd = phase.value
        elif phase.kind == "brake":
            a_cmd = -phase.value
        else:
            a_cmd = None
        wheel_speeds = [p.abs_radius_m * w for w in s.omega_rad_s]
        resist = 0.5 * p.air_density_kg_m3 * p.drag_area_m2 * v * v
        resist += p.rolling_resistance * p.mass_kg * GRAVITY
        if a_cmd is None:
            demand = 0.0
        else:
            # the driver closes the loop on the felt acceleration (the integral, clamped)
            self.driver_i_n += 1.5 * p.mass_kg * (a_cmd - accel_noisy) * dt
            self.driver_i_n = max(-3000.0, min(3000.0, self.driver_i_n))
            demand = p.mass_kg * a_cmd + resist + self.driver_i_n
        s.pedal = demand < -200.0
        gains = 2 * p.brake_gain_front_nm_bar + 2 * p.brake_gain_rear_nm_bar
        master = min(p.brake_max_bar, -demand * p.abs_radius_m / gains) if s.pedal else 0.0
        s.master_bar = master
        # ABS: reference speed from the fastest wheel, decaying at the measured deceleration
        rear = 0.5 * (wheel_speeds[2] + wheel_speeds[3])
        if master > 0.5:
            decay = (abs(accel_noisy) + 1.5) * dt
            self.v_ref = max(max(wheel_speeds), self.v_ref - decay)
        else:
            self.v_ref = rear
        active = False
        for i in range(4):
            slip = (wheel_speeds[i] - self.v_ref) / max(self.v_ref, 1.0)
            if master <= 0.5 or self.v_ref < 3.0:
                self.abs_cmd_bar[i] = master
                self.abs_engaged[i] = False
                continue
            if slip < p.abs_dump_slip:
                self.abs_engaged[i] = True
                self.abs_cmd_bar[i] = max(
                    0.0, min(self.abs_cmd_bar[i], self.brake_bar[i]) - p.abs_dump_bar_s * dt
                )
            elif slip < p.abs_hold_slip and self.abs_engaged[i]:
                pass  # hold
            elif self.abs_engaged[i]:
                self.abs_cmd_bar[i] = min(master, self.abs_cmd_bar[i] + p.abs_build_bar_s * dt)
                if self.abs_cmd_bar[i] >= master:
                    self.abs_engaged[i] = False
            else:
                self.abs_cmd_bar[i] = master
            active = active or self.abs_engaged[i]
        s.abs_active = active
        # traction control: the front wheels' slip against the rear wheels' speed
        drive = max(0.0, demand) if not s.pedal else 0.0
        drive = min(drive, p.engine_max_force_n, p.engine_max_power_w / max(v, 1.0))
        front_slip = (max(wheel_speeds[0], wheel_speeds[1]) - rear) / max(rear, 1.0)
        if front_slip > p.tcs_slip and drive > 0:
            cut = (20000.0 * (front_slip - p.tcs_slip) + 2000.0) * dt
            self.tcs_limit_n = max(0.0, min(self.tcs_limit_n, s.engine_force_n) - cut)
        elif front_slip < p.tcs_release_slip or drive <= 0:  # between the two: hold
            self.tcs_limit_n = min(p.engine_max_force_n, self.tcs_limit_n + 1500.0 * dt)
        s.tcs_active = drive > self.tcs_limit_n + 1.0
        self.engine_cmd_n = min(drive, self.tcs_limit_n)

    def _truth(self) -> None:
        s = self.s
        braking = s.master_bar > 0.5
        idx = range(4) if braking else range(2)
        fz = sum(s.fz_n[i] for i in idx)
        used = abs(sum(s.fx_n[i] for i in idx)) / fz
        mu = min(s.mu_front, s.mu_rear) if braking else s.mu_front
        s.excited = s.abs_active or s.tcs_active or used >= 0.5 * mu

    def run(
        self, emit: Callable[[State], None], dt: float = 1e-3, control_dt: float = 5e-3
    ) -> None:
        s = self.s
        n_control = round(control_dt / dt)
        step = 0
        for phase in self.cycle.phases:
            end = s.t_s + phase.duration_s
            while s.t_s < end - 1e-9:
                if step % n_control == 0:
                    noisy = s.accel_meas_m_s2 + float(self.rng.normal(0.0, self.p.accel_noise_m_s2))
                    self._control(phase, control_dt, noisy - self.p.accel_bias_m_s2)
                self._plant_step(dt)
                step += 1
                s.t_s = step * dt
                self._truth()
                emit(s)
