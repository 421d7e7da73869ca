"""Simulation scenarios: the road condition theta(t) and the wheel torque u(t) as data.

A scenario is a YAML file in ``configs/scenarios/`` (or any path) loaded by :func:`load_scenario`.
It declares everything a run needs, so adding one needs no code::

    description: dry, step to wet at 2 s, smooth to snow 4-9 s
    duration_s: 12.0
    rate_hz: 1000            # sample rate of the omega measurement (default 1000)
    noise_variance: 0.1      # R, (rad/s)^2, of the omega measurement
    seed: 1                  # numpy.random.default_rng seed of the measurement noise
    v0_m_s: 30.0
    omega0_rad_s: null       # optional, default free rolling v0/r
    theta:                   # a Profile
      start: 1.0
      changes:
        - {at_s: 2.0, to: 1.25}                                  # step
        - {at_s: 4.0, to: 1.667, over_s: 5.0, shape: smooth}     # cosine blend over 4-9 s
    torque:                  # N m, negative brakes
      start: 0.0
      changes: [{at_s: 0.0, to: -1.6, over_s: 0.2, shape: smooth}]
      sine: {amplitude: 0.2, frequency_hz: 1.0, from_s: 0.2}

A :class:`Profile` starts at ``start``; each change moves the value from wherever it is to ``to``,
beginning at ``at_s`` and lasting ``over_s`` seconds (0: a step, right-continuous, so the new value
holds at ``t = at_s``) with shape ``step``, ``linear`` or ``smooth`` (half cosine: zero slope at
both ends). Changes are in time order and do not overlap. An optional ``sine`` term
``amplitude*sin(2 pi f (t - from_s) + phase)``, active for ``from_s <= t < until_s``, adds
excitation. Errors are :class:`~roadest_can.errors.ConfigError` naming file, key and problem.
"""

from __future__ import annotations

import dataclasses
import enum
import math
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from roadest_can.errors import ConfigError
from roadest_can.physics.params import VehicleParams
from roadest_can.resources import scenario_path
from roadest_can.typed_config import build, load_yaml


class Shape(enum.Enum):
    """How a profile change goes from the old value to the new one."""

    STEP = "step"
    LINEAR = "linear"
    SMOOTH = "smooth"  # half cosine, zero slope at both ends


#: s; the longest scenario. The virtual ECU simulates a whole run before it plays it (in memory),
#: so a typo such as ``duration_s: 1e6`` must fail here, not fill the memory or the disk
MAX_DURATION_S = 3600.0


@dataclass(frozen=True)
class Change:
    """One transition of a :class:`Profile`."""

    at_s: float  #: s, start of the transition
    to: float  #: value reached at ``at_s + over_s``
    over_s: float = 0.0  #: s, duration (0 = step)
    shape: str = ""  #: "step" | "linear" | "smooth"; default step if over_s == 0 else linear

    def __post_init__(self) -> None:
        if self.at_s < 0:
            raise ConfigError("scenario", "at_s", f"must be >= 0, got {self.at_s}")
        if self.over_s < 0:
            raise ConfigError("scenario", "over_s", f"must be >= 0, got {self.over_s}")
        if not self.shape:
            object.__setattr__(self, "shape", "step" if self.over_s == 0 else "linear")
        try:
            shape = Shape(self.shape)
        except ValueError:
            choices = ", ".join(s.value for s in Shape)
            raise ConfigError(
                "scenario", "shape", f"{self.shape!r} is not one of {choices}"
            ) from None
        if (shape is Shape.STEP) != (self.over_s == 0):
            raise ConfigError(
                "scenario", "shape", f"{self.shape!r} does not fit over_s = {self.over_s}"
            )

    @property
    def end_s(self) -> float:
        return self.at_s + self.over_s


@dataclass(frozen=True)
class Sine:
    """Excitation term ``amplitude*sin(2 pi frequency_hz (t - from_s) + phase)``."""

    amplitude: float  #: in the profile's unit
    frequency_hz: float  #: Hz
    phase_deg: float = 0.0  #: degrees, at ``t = from_s``
    from_s: float = 0.0  #: s, first instant the term is on
    until_s: float | None = None  #: s, first instant it is off again (None: never)

    def __post_init__(self) -> None:
        if self.frequency_hz <= 0:
            raise ConfigError("scenario", "frequency_hz", f"must be > 0, got {self.frequency_hz}")
        if self.from_s < 0:
            raise ConfigError("scenario", "from_s", f"must be >= 0, got {self.from_s}")
        if self.until_s is not None and self.until_s <= self.from_s:
            raise ConfigError("scenario", "until_s", "must be after from_s")

    def value_at(self, t_s: float) -> float:
        if t_s < self.from_s or (self.until_s is not None and t_s >= self.until_s):
            return 0.0
        phase = math.radians(self.phase_deg)
        angle = 2.0 * math.pi * self.frequency_hz * (t_s - self.from_s) + phase
        return self.amplitude * math.sin(angle)


@dataclass(frozen=True)
class Profile:
    """A piecewise signal of time: ``start``, then ``changes``, plus an optional ``sine``."""

    start: float
    changes: tuple[Change, ...] = ()
    sine: Sine | None = None

    def __post_init__(self) -> None:
        for i in range(1, len(self.changes)):
            if self.changes[i].at_s < self.changes[i - 1].end_s:
                raise ConfigError(
                    "scenario",
                    f"changes[{i}].at_s",
                    f"{self.changes[i].at_s} s starts before the previous change ends "
                    f"({self.changes[i - 1].end_s} s): changes must be in order, not overlapping",
                )

    def bounds(self) -> tuple[float, float]:
        """(min, max) the profile can reach (transitions are monotone; plus the sine amplitude)."""
        values = [self.start] + [c.to for c in self.changes]
        amp = abs(self.sine.amplitude) if self.sine is not None else 0.0
        return min(values) - amp, max(values) + amp

    def value_at(self, t_s: float) -> float:
        value = self.start
        for change in self.changes:
            if t_s < change.at_s:
                break
            if t_s >= change.end_s:
                value = change.to
                continue
            frac = (t_s - change.at_s) / change.over_s
            if change.shape == Shape.SMOOTH.value:
                frac = 0.5 - 0.5 * math.cos(math.pi * frac)
            value += (change.to - value) * frac
            break
        if self.sine is not None:
            value += self.sine.value_at(t_s)
        return value


@dataclass(frozen=True)
class Scenario:
    """A simulation run: road condition, torque, measurement and initial state (module doc)."""

    name: str  #: the file's stem unless the YAML gives one
    description: str
    duration_s: float  #: s
    noise_variance: float  #: R, (rad/s)^2, variance of the omega measurement noise
    seed: int  #: seed of ``numpy.random.default_rng`` for the measurement noise
    v0_m_s: float  #: m/s, initial vehicle speed
    theta: Profile  #: road condition (1 dry, 1.25 wet, 1.67 snow, 2.5 ice)
    torque: Profile  #: N m, wheel torque (negative brakes)
    rate_hz: float = 1000.0  #: Hz, sample rate of the measurement
    omega0_rad_s: float | None = None  #: rad/s, initial wheel speed (None: free rolling v0/r)
    source: str = field(default="scenario", compare=False)  #: file it was loaded from

    def __post_init__(self) -> None:
        for key in ("duration_s", "noise_variance", "v0_m_s", "rate_hz", "seed", "omega0_rad_s"):
            value = getattr(self, key)
            if value is None and key == "omega0_rad_s":
                continue
            if isinstance(value, bool) or not isinstance(value, (int, float)):
                raise ConfigError(self.source, key, f"expected a number, got {value!r}")
            if not math.isfinite(value):
                raise ConfigError(self.source, key, f"must be finite, got {value!r}")
        if not isinstance(self.seed, int):
            raise ConfigError(self.source, "seed", f"expected an integer, got {self.seed!r}")
        checks = (
            ("duration_s", self.duration_s > 0, "must be > 0"),
            (
                "duration_s",
                self.duration_s <= MAX_DURATION_S,
                f"must be at most {MAX_DURATION_S:g} s",
            ),
            ("rate_hz", self.rate_hz > 0, "must be > 0"),
            ("noise_variance", self.noise_variance >= 0, "must be >= 0"),
            ("seed", self.seed >= 0, "must be >= 0"),
            ("v0_m_s", self.v0_m_s >= 0, "must be >= 0"),
            ("omega0_rad_s", self.omega0_rad_s is None or self.omega0_rad_s >= 0, "must be >= 0"),
        )
        for key, ok, problem in checks:
            if not ok:
                raise ConfigError(self.source, key, f"{problem}, got {getattr(self, key)!r}")
        if self.duration_s * self.rate_hz < 1:
            raise ConfigError(self.source, "duration_s", "shorter than one sample period")
        low, _ = self.theta.bounds()
        if low <= 0:
            raise ConfigError(self.source, "theta", f"must stay > 0, can reach {low}")

    @property
    def n_samples(self) -> int:
        """Samples at ``t_k = k/rate_hz`` for ``k = 0 .. n-1``, ending at ``duration_s``."""
        return int(math.floor(self.duration_s * self.rate_hz + 1e-9)) + 1

    def theta_at(self, t_s: float) -> float:
        return self.theta.value_at(t_s)

    def torque_at(self, t_s: float) -> float:
        """Wheel torque [N m] at ``t_s``; negative brakes."""
        return self.torque.value_at(t_s)

    def initial_state(self, params: VehicleParams) -> tuple[float, float, float]:
        """(v, omega, z) at t = 0: omega free rolling ``v0/r`` unless given, z = 0."""
        omega = self.v0_m_s / params.r if self.omega0_rad_s is None else self.omega0_rad_s
        return (self.v0_m_s, omega, 0.0)

    def replace(self, **overrides: Any) -> Scenario:
        """A copy with some fields changed (``noise_variance``, ``rate_hz``, ``seed``, ...)."""
        known = {f.name for f in dataclasses.fields(self)}
        for key in overrides:
            if key not in known:
                raise ConfigError(
                    self.source, key, f"unknown scenario field (known: {sorted(known)})"
                )
        return dataclasses.replace(self, **overrides)


_REQUIRED = ("description", "duration_s", "noise_variance", "seed", "v0_m_s", "theta", "torque")


def load_scenario(name_or_path: str | os.PathLike[str]) -> Scenario:
    """Load ``configs/scenarios/<name>.yaml`` (``load_scenario("paper")``) or a YAML path."""
    path = scenario_path(name_or_path)
    return scenario_from_mapping(load_yaml(path), path)


def scenario_from_mapping(mapping: Any, source: str | Path) -> Scenario:
    """Build and validate a :class:`Scenario` from a parsed YAML mapping."""
    if not isinstance(mapping, dict):
        raise ConfigError(source, "<top level>", "expected a mapping of scenario keys")
    if "source" in mapping:
        raise ConfigError(source, "source", "unknown key (set from the file's path)")
    if mapping.get("kind") == "car":
        raise ConfigError(
            source, "kind", "a four-wheel car scenario (roadest_can.carsim), not a one-wheel one"
        )
    for key in _REQUIRED:
        if key not in mapping:
            raise ConfigError(
                source, key, "missing (a scenario declares all of: " + ", ".join(_REQUIRED) + ")"
            )
    values = dict(mapping)
    values.setdefault("name", Path(source).stem)
    values["source"] = str(source)
    return build(Scenario, values, source)
