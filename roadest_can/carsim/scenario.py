"""Car scenarios: the road, the driver, the sensors and the bus of a four-wheel run, as data.

A car scenario is a YAML file in ``configs/scenarios/`` with ``kind: car`` (the one-wheel
scenarios of :mod:`roadest_can.physics.scenario` have no ``kind``)::

    kind: car
    description: dry, then a wet stretch from 500 m
    vehicle: compact_suv          # default vehicle profile (``--vehicle`` overrides)
    duration_s: 60.0
    seed: 16001                   # every random draw of the run (noise, radii, phases)
    v0_m_s: 16.7
    road:
      along: distance             # distance (m, front axle first, rear axle a wheelbase later)
                                  # or time (s, all wheels at once)
      theta: {start: 1.0, changes: [{at: 500.0, to: 2.0, over: 10.0}]}
      grade: {start: 0.0, changes: [{at: 200.0, to: 6.0, over: 50.0}]}   # %, optional
    driver:                       # phases in order, each lasting for_s
      - {action: cruise, for_s: 10.0, speed_kmh: 60.0}
      - {action: accelerate, for_s: 5.0, accel_m_s2: 2.0}
      - {action: brake, for_s: 4.0, decel_m_s2: 4.0}
      - {action: coast, for_s: 5.0}
    sensors: {wheel_speed_noise_kmh: 0.03, accel_bias_m_s2: 0.12, radius_error: null}
    bus: {drive_force: true, foreign_traffic: rav4_2019}
    abs: {}                       # ABS, TCS and actuator settings: defaults in the dataclasses
    tcs: {}
    actuators: {}
    faults:                       # optional: sensor and bus faults over [from_s, until_s)
      - {kind: wheel_fault, wheel: rl, from_s: 20.0, until_s: 25.0}
      - {kind: drop, message: KINEMATICS, from_s: 30.0, until_s: 31.0}

Road changes go from the value before to ``to``, starting at ``at`` and lasting ``over`` (in the
unit of ``along``), with shape ``step``, ``linear`` or ``smooth`` as the one-wheel profiles.
Errors are :class:`~roadest_can.errors.ConfigError` naming file, key and problem.
"""

from __future__ import annotations

import enum
import math
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from roadest_can.errors import ConfigError
from roadest_can.physics.scenario import MAX_DURATION_S, Shape
from roadest_can.resources import scenario_path
from roadest_can.typed_config import build, load_yaml


class Along(enum.Enum):
    DISTANCE = "distance"
    TIME = "time"


class Action(enum.Enum):
    CRUISE = "cruise"  #: hold speed_kmh (speed controller: drives or brakes gently)
    ACCELERATE = "accelerate"  #: demand accel_m_s2 (plus an optional sine)
    BRAKE = "brake"  #: demand decel_m_s2 (brake pedal)
    COAST = "coast"  #: no pedal


@dataclass(frozen=True)
class RoadChange:
    at: float  #: m or s (``road.along``), start of the change
    to: float  #: value reached at ``at + over`` (theta, or grade in %)
    over: float = 0.0  #: m or s, length of the change (0: a step)
    shape: str = ""  #: step | linear | smooth (default step if over == 0 else smooth)

    def __post_init__(self) -> None:
        if self.at < 0 or self.over < 0:
            raise ConfigError("scenario", "at" if self.at < 0 else "over", "must be >= 0")
        if not self.shape:
            object.__setattr__(self, "shape", "step" if self.over == 0 else "smooth")
        try:
            shape = Shape(self.shape)
        except ValueError:
            raise ConfigError("scenario", "shape", f"{self.shape!r} is not a shape") from None
        if (shape is Shape.STEP) != (self.over == 0):
            raise ConfigError("scenario", "shape", f"{self.shape!r} does not fit over={self.over}")


@dataclass(frozen=True)
class RoadProfile:
    """A value along the road: ``start``, then ``changes`` in order, not overlapping."""

    start: float
    changes: tuple[RoadChange, ...] = ()

    def __post_init__(self) -> None:
        for i in range(1, len(self.changes)):
            prev = self.changes[i - 1]
            if self.changes[i].at < prev.at + prev.over:
                raise ConfigError(
                    "scenario", f"changes[{i}].at", "changes must be in order, not overlapping"
                )

    def value_at(self, s: float) -> float:
        value = self.start
        for change in self.changes:
            if s < change.at:
                break
            if s >= change.at + change.over:
                value = change.to
                continue
            frac = (s - change.at) / change.over
            if change.shape == Shape.SMOOTH.value:
                frac = 0.5 - 0.5 * math.cos(math.pi * frac)
            return value + (change.to - value) * frac
        return value

    def values(self) -> list[float]:
        return [self.start] + [c.to for c in self.changes]


@dataclass(frozen=True)
class RoadTheta(RoadProfile):
    """theta along the road (> 0 everywhere)."""

    def __post_init__(self) -> None:
        super().__post_init__()
        for i, value in enumerate(self.values()):
            if not 0 < value <= MAX_THETA:
                key = "start" if i == 0 else f"changes[{i - 1}].to"
                raise ConfigError(
                    "scenario", key, f"theta must be > 0 and at most {MAX_THETA:g}, got {value}"
                )


MAX_GRADE_PCT = 30.0  #: %, steeper is not a road
MAX_THETA = 100.0  #: the road's theta at most (mu_max = mu_s / theta: a hundredth of mu_s)
#: upper limits of a driver phase's figures: a car's top speed (v0_m_s's 70 m/s), 2 g
PHASE_LIMITS = {
    "speed_kmh": 252.0,
    "accel_m_s2": 20.0,
    "decel_m_s2": 20.0,
    "sine_m_s2": 20.0,
    "sine_hz": 50.0,
}
#: limits of the sensor figures (absolute values): km/h, m/s^2 and a fraction
SENSOR_LIMITS = {
    "wheel_speed_noise_kmh": 10.0,
    "accel_noise_m_s2": 10.0,
    "accel_bias_m_s2": 5.0,
    "drive_force_error": 0.5,
}


@dataclass(frozen=True)
class RoadGrade(RoadProfile):
    """The road's grade in % (rise over run times 100, positive uphill), +-30 % at most."""

    start: float = 0.0

    def __post_init__(self) -> None:
        super().__post_init__()
        for i, value in enumerate(self.values()):
            if abs(value) > MAX_GRADE_PCT:
                key = "start" if i == 0 else f"changes[{i - 1}].to"
                raise ConfigError("scenario", key, f"grade {value} % beyond +-{MAX_GRADE_PCT} %")


@dataclass(frozen=True)
class Road:
    theta: RoadTheta
    along: str = "distance"  #: distance | time
    grade: RoadGrade = field(default_factory=RoadGrade)  #: % (default level)

    def __post_init__(self) -> None:
        try:
            Along(self.along)
        except ValueError:
            raise ConfigError("scenario", "along", "must be distance or time") from None

    def theta_at(self, t_s: float, x_m: float) -> float:
        """theta at time ``t_s`` under a wheel at distance ``x_m``."""
        return self.theta.value_at(x_m if self.along == Along.DISTANCE.value else t_s)

    def grade_rad_at(self, t_s: float, x_m: float) -> float:
        """The road's slope angle, rad (positive uphill), at ``t_s`` and distance ``x_m``."""
        pct = self.grade.value_at(x_m if self.along == Along.DISTANCE.value else t_s)
        return math.atan(pct / 100.0)


@dataclass(frozen=True)
class Phase:
    action: str  #: cruise | accelerate | brake | coast
    for_s: float  #: s, how long the phase lasts
    speed_kmh: float | None = None  #: cruise: set speed
    accel_m_s2: float | None = None  #: accelerate: demanded acceleration
    decel_m_s2: float | None = None  #: brake: demanded deceleration (positive)
    sine_m_s2: float = 0.0  #: accelerate/cruise: amplitude of an added sine in the demand
    sine_hz: float = 0.5  #: Hz, its frequency

    def __post_init__(self) -> None:
        try:
            action = Action(self.action)
        except ValueError:
            choices = ", ".join(a.value for a in Action)
            raise ConfigError(
                "scenario", "action", f"{self.action!r} not one of {choices}"
            ) from None
        if not self.for_s > 0:
            raise ConfigError("scenario", "for_s", "must be > 0")
        need = {
            Action.CRUISE: "speed_kmh",
            Action.ACCELERATE: "accel_m_s2",
            Action.BRAKE: "decel_m_s2",
        }.get(action)
        if need is not None and getattr(self, need) is None:
            raise ConfigError("scenario", need, f"a {self.action} phase needs it")
        for key in ("speed_kmh", "accel_m_s2", "decel_m_s2"):
            value = getattr(self, key)
            if value is not None and key != need:
                raise ConfigError("scenario", key, f"not used by a {self.action} phase")
            if value is not None and not value >= 0:
                raise ConfigError("scenario", key, "must be >= 0")
            if value is not None and value > PHASE_LIMITS[key]:
                raise ConfigError(
                    "scenario", key, f"must be at most {PHASE_LIMITS[key]:g}, got {value:g}"
                )
        if self.sine_hz <= 0 or self.sine_m_s2 < 0:
            raise ConfigError("scenario", "sine_hz", "sine_hz must be > 0, sine_m_s2 >= 0")
        for key in ("sine_m_s2", "sine_hz"):
            if getattr(self, key) > PHASE_LIMITS[key]:
                raise ConfigError("scenario", key, f"must be at most {PHASE_LIMITS[key]:g}")


@dataclass(frozen=True)
class Sensors:
    wheel_speed_noise_kmh: float = 0.03  #: km/h, standard deviation per wheel and sample
    #: fractional rolling-radius error per wheel (FL, FR, RL, RR) against the profile's radius,
    #: which the ABS ECU uses to convert to km/h; null: drawn from the seed, uniform +-1 %
    radius_error: tuple[float, ...] | None = None
    accel_bias_m_s2: float = 0.12  #: m/s^2, constant accelerometer offset
    accel_noise_m_s2: float = 0.04  #: m/s^2, standard deviation
    drive_force_error: float = 0.0  #: fractional error of the reported FDRV (e.g. 0.03)

    def __post_init__(self) -> None:
        for key in ("wheel_speed_noise_kmh", "accel_noise_m_s2"):
            if getattr(self, key) < 0:
                raise ConfigError("scenario", key, "must be >= 0")
        for key, limit in SENSOR_LIMITS.items():
            if abs(getattr(self, key)) > limit:
                raise ConfigError("scenario", key, f"must be within +-{limit:g}")
        if self.radius_error is not None:
            if len(self.radius_error) != 4:
                raise ConfigError("scenario", "radius_error", "needs 4 values (FL, FR, RL, RR)")
            if max(abs(e) for e in self.radius_error) > 0.05:
                raise ConfigError("scenario", "radius_error", "more than 5 % is not a tyre")


@dataclass(frozen=True)
class Bus:
    drive_force: bool = True  #: the car sends ENG2F41 FDRV (not every car has it)
    foreign_traffic: str | None = "rav4_2019"  #: table in configs/traffic/, or null for none
    wheel_speeds_hz: float = 80.0  #: WHEEL_SPEEDS 0xAA (openpilot checks it at 80 Hz)
    kinematics_hz: float = 80.0  #: KINEMATICS 0x24 (ACCEL_X)
    brake_module_hz: float = 40.0  #: BRAKE_MODULE 0x226 (openpilot: 40 Hz)
    speed_hz: float = 33.3  #: SPEED 0xB4 (30 ms: scripts/car_traffic_from_log.py estimate)
    drive_force_hz: float = 50.0  #: ENG2F41 0x77 (not in the recording: an assumption)
    truth_hz: float = 100.0  #: SimTruth 0x7F0 and SimTruthCar 0x7F1

    def __post_init__(self) -> None:
        for key in (
            "wheel_speeds_hz",
            "kinematics_hz",
            "brake_module_hz",
            "speed_hz",
            "drive_force_hz",
            "truth_hz",
        ):
            value = getattr(self, key)
            if not 0 < value <= 1000:
                raise ConfigError("scenario", key, f"must be in (0, 1000] Hz, got {value}")


@dataclass(frozen=True)
class AbsConfig:
    enabled: bool = True
    release_slip: float = 0.15  #: release the wheel's pressure below this slip (braking)
    reapply_slip: float = 0.07  #: build it again once the slip is back above this
    min_speed_m_s: float = 2.0  #: m/s, ABS off below (the wheels may lock at the stop)
    dump_bar_s: float = 800.0  #: bar/s, pressure release rate
    reapply_bar_s: float = 250.0  #: bar/s, pressure build rate while ABS cycles

    def __post_init__(self) -> None:
        if not 0 < self.reapply_slip < self.release_slip < 1:
            raise ConfigError("scenario", "abs", "need 0 < reapply_slip < release_slip < 1")


@dataclass(frozen=True)
class TcsConfig:
    enabled: bool = True
    target_slip: float = 0.08  #: driven-wheel slip the traction control holds at most
    gain_n_s: float = 60000.0  #: N/s per unit slip, rate of the drive force limit
    recover_fraction: float = 0.25  #: the limit rises this much slower than it falls

    def __post_init__(self) -> None:
        if not 0 < self.target_slip < 1 or self.gain_n_s <= 0 or not 0 < self.recover_fraction:
            raise ConfigError(
                "scenario", "tcs", "need 0 < target_slip < 1, gain_n_s > 0, recover_fraction > 0"
            )


@dataclass(frozen=True)
class Actuators:
    max_drive_force_n: float = 7000.0  #: N at the wheels (first gear)
    max_power_w: float = 150000.0  #: W at the wheels (2.5 L, 152 kW at the crank)
    engine_lag_s: float = 0.15  #: s, first-order lag of the drive force
    brake_lag_s: float = 0.08  #: s, first-order lag of the master-cylinder pressure
    brake_gain_front_nm_bar: float = 21.0  #: N m/bar per front wheel (70 % front bias)
    brake_gain_rear_nm_bar: float = 9.0  #: N m/bar per rear wheel
    max_pressure_bar: float = 180.0  #: bar
    cruise_gain_1_s: float = 0.6  #: 1/s, speed controller: m/s^2 per m/s of speed error

    def __post_init__(self) -> None:
        for key in (
            "max_drive_force_n",
            "max_power_w",
            "engine_lag_s",
            "brake_lag_s",
            "brake_gain_front_nm_bar",
            "brake_gain_rear_nm_bar",
            "max_pressure_bar",
            "cruise_gain_1_s",
        ):
            if not getattr(self, key) > 0:
                raise ConfigError("scenario", key, "must be > 0")


class FaultKind(enum.Enum):
    WHEEL_FAULT = "wheel_fault"  #: the wheel's FAULT bit set, its speed reads 0
    WHEEL_FROZEN = "wheel_frozen"  #: the wheel's speed stuck at its last value, no fault bit
    BRAKE_STUCK = "brake_stuck"  #: BRAKE_PRESSED stuck at ``value`` (0 or 1)
    ACCEL_OFFSET = "accel_offset"  #: ACCEL_X off by ``value`` m/s^2 (implausible if large)
    DROP = "drop"  #: ``message`` not sent


#: messages a ``drop`` fault can name
DROPPABLE = ("WHEEL_SPEEDS", "KINEMATICS", "BRAKE_MODULE", "SPEED", "ENG2F41")
WHEEL_KEYS = ("fl", "fr", "rl", "rr")


@dataclass(frozen=True)
class Fault:
    """A sensor or bus fault over ``[from_s, until_s)`` (the truth frames are never affected)."""

    kind: str
    from_s: float
    until_s: float
    wheel: str | None = None  #: wheel_fault, wheel_frozen: fl | fr | rl | rr
    message: str | None = None  #: drop: one of DROPPABLE
    value: float | None = None  #: brake_stuck (0/1), accel_offset (m/s^2)

    def __post_init__(self) -> None:
        try:
            kind = FaultKind(self.kind)
        except ValueError:
            choices = ", ".join(k.value for k in FaultKind)
            raise ConfigError("scenario", "kind", f"{self.kind!r} not one of {choices}") from None
        if not 0 <= self.from_s < self.until_s:
            raise ConfigError("scenario", "until_s", "need 0 <= from_s < until_s")
        wheel_kind = kind in (FaultKind.WHEEL_FAULT, FaultKind.WHEEL_FROZEN)
        if wheel_kind != (self.wheel is not None) or (
            self.wheel is not None and self.wheel not in WHEEL_KEYS
        ):
            raise ConfigError("scenario", "wheel", f"{self.kind} needs wheel fl|fr|rl|rr (only)")
        if (kind is FaultKind.DROP) != (self.message is not None) or (
            self.message is not None and self.message not in DROPPABLE
        ):
            raise ConfigError("scenario", "message", f"drop (only) needs one of {DROPPABLE}")
        valued = kind in (FaultKind.BRAKE_STUCK, FaultKind.ACCEL_OFFSET)
        if valued != (self.value is not None):
            raise ConfigError(
                "scenario",
                "value",
                f"{self.kind} needs value" if valued else f"{self.kind} takes no value",
            )
        if kind is FaultKind.BRAKE_STUCK and self.value not in (0.0, 1.0):
            raise ConfigError("scenario", "value", "brake_stuck value must be 0 or 1")

    def active(self, t_s: float) -> bool:
        return self.from_s <= t_s < self.until_s


@dataclass(frozen=True)
class CarScenario:
    """A four-wheel run (module doc)."""

    name: str
    description: str
    duration_s: float
    seed: int
    v0_m_s: float
    road: Road
    driver: tuple[Phase, ...]
    kind: str = "car"
    vehicle: str = "compact_suv"
    sensors: Sensors = field(default_factory=Sensors)
    bus: Bus = field(default_factory=Bus)
    abs: AbsConfig = field(default_factory=AbsConfig)
    tcs: TcsConfig = field(default_factory=TcsConfig)
    actuators: Actuators = field(default_factory=Actuators)
    faults: tuple[Fault, ...] = ()
    source: str = field(default="scenario", compare=False)

    def __post_init__(self) -> None:
        if self.kind != "car":
            raise ConfigError(self.source, "kind", "must be car")
        if not self.duration_s > 0:
            raise ConfigError(self.source, "duration_s", "must be > 0")
        if self.duration_s > MAX_DURATION_S:  # 1e9 would simulate for days, and fill the disk
            raise ConfigError(self.source, "duration_s", f"must be at most {MAX_DURATION_S:g} s")
        if self.seed < 0:
            raise ConfigError(self.source, "seed", "must be >= 0")
        if not 0 <= self.v0_m_s < 70:
            raise ConfigError(self.source, "v0_m_s", "must be in [0, 70) m/s")
        if not self.driver:
            raise ConfigError(self.source, "driver", "needs at least one phase")

    def phase_at(self, t_s: float) -> Phase:
        """The driver's phase at ``t_s`` (the last one holds after the phases end)."""
        end = 0.0
        for phase in self.driver:
            end += phase.for_s
            if t_s < end:
                return phase
        return self.driver[-1]


_REQUIRED = ("description", "duration_s", "seed", "v0_m_s", "road", "driver")


def is_car_scenario(name_or_path: str | os.PathLike[str]) -> bool:
    """True when the scenario file says ``kind: car``."""
    mapping = load_yaml(scenario_path(name_or_path))
    return isinstance(mapping, dict) and mapping.get("kind") == "car"


def load_car_scenario(name_or_path: str | os.PathLike[str]) -> CarScenario:
    path = scenario_path(name_or_path)
    return car_scenario_from_mapping(load_yaml(path), path)


def car_scenario_from_mapping(mapping: Any, source: str | Path) -> CarScenario:
    if not isinstance(mapping, dict):
        raise ConfigError(source, "<top level>", "expected a mapping of scenario keys")
    if "source" in mapping:
        raise ConfigError(source, "source", "unknown key (set from the file's path)")
    for key in _REQUIRED:
        if key not in mapping:
            raise ConfigError(
                source, key, "missing (a car scenario declares: " + ", ".join(_REQUIRED) + ")"
            )
    values = dict(mapping)
    values.setdefault("name", Path(source).stem)
    values["source"] = str(source)
    return build(CarScenario, values, source)
