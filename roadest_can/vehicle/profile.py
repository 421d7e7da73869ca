"""Vehicle profiles (``configs/vehicles/<name>.yaml``): a whole car as typed, validated config.

A profile gives what the vehicle-level estimator and the four-wheel simulator need: mass, rolling
radius per wheel, wheel inertia, the static axle load share, centre-of-gravity height, wheelbase,
drag area, rolling resistance, the driven axle, the physical range of the road parameter theta
and the LuGre tyre parameters per unit normal load (the names of ``configs/vehicle.yaml``).
:meth:`VehicleProfile.wheel_params` turns one wheel into the one-wheel
:class:`~roadest_can.physics.params.VehicleParams`, so the LuGre code is reused per wheel; the
``paper_wheel`` profile gives exactly ``configs/vehicle.yaml`` (test ``tests/vehicle``).
"""

from __future__ import annotations

import dataclasses
import enum
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from roadest_can.errors import ConfigError
from roadest_can.physics.params import TYRE_LIMITS, WHEEL_LIMITS, VehicleParams
from roadest_can.resources import named_or_path
from roadest_can.typed_config import build, load_yaml, require_at_most, require_signs

GRAVITY_M_S2 = 9.81  #: m/s^2, standard gravity (the value the one-wheel model's configs assume)


class Axle(enum.Enum):
    FRONT = "front"
    REAR = "rear"


class Wheel(enum.Enum):
    """The four wheels; the value is the lower-case key used in profiles and signal maps."""

    FL = "fl"
    FR = "fr"
    RL = "rl"
    RR = "rr"

    # The estimator keys its per-wheel state by Wheel, tens of dict look-ups per frame; Enum's
    # own __hash__ is Python code (hash of the name). Members are singletons compared by
    # identity, so the identity hash, a C slot, is the same contract at a fraction of the cost.
    __hash__ = object.__hash__

    @property
    def axle(self) -> Axle:
        return Axle.FRONT if self in (Wheel.FL, Wheel.FR) else Axle.REAR


class DrivenAxle(enum.Enum):
    FRONT = "front"
    REAR = "rear"
    ALL = "all"

    def drives(self, wheel: Wheel) -> bool:
        """True when the engine drives ``wheel``."""
        return self is DrivenAxle.ALL or self.value == wheel.axle.value


@dataclass(frozen=True)
class TyreParams:
    """LuGre tyre parameters per unit normal load (eq. (3)-(6)), named as configs/vehicle.yaml."""

    sigma0: float  #: 1/m, bristle stiffness
    sigma1: float  #: s/m, bristle damping
    sigma2: float  #: s/m, viscous relative damping
    mu_c: float  #: Coulomb friction coefficient
    mu_s: float  #: static friction coefficient (mu_max = mu_s / theta)
    v_s: float  #: m/s, Stribeck velocity
    L: float  #: m, contact patch length
    kappa: float  #: Deur's lumped-model factor
    sigma_omega: float = 0.0  #: N m s/rad, viscous wheel friction
    sigma2_in_wheel_row: bool = False  #: False: eq. (7) as printed
    abs_eps_m_s: float = 1.0e-4  #: m/s, smoothing of |v_r|
    abs_eps_rad_s: float = 1.0e-3  #: rad/s, smoothing of |omega|

    def __post_init__(self) -> None:
        require_signs(
            "tyre",
            self,
            positive=("sigma0", "sigma1", "mu_c", "mu_s", "v_s", "L", "kappa"),
            non_negative=("sigma2", "sigma_omega"),
        )
        if self.mu_s < self.mu_c:
            raise ConfigError("tyre", "mu_s", "must be >= mu_c")
        require_at_most("tyre", self, TYRE_LIMITS)

    @property
    def slip_stiffness(self) -> float:
        """Slope of the steady-state mu(slip) at zero slip, sigma0 L / kappa (per unit slip)."""
        return self.sigma0 * self.L / self.kappa


_FRONT_WHEELS = frozenset((Wheel.FL, Wheel.FR))

#: upper limits of a profile's figures, far beyond any road vehicle (a 100 t truck, a 5 m high
#: centre of gravity): above them a profile is a typo, and the estimator's arithmetic overflows
#: or fits nonsense with status OK (scripts/hostile_inputs.py)
PROFILE_LIMITS: dict[str, float] = {
    "mass_kg": 100_000.0,
    "wheel_inertia_kg_m2": WHEEL_LIMITS["J"],
    "cg_height_m": 5.0,
    "wheelbase_m": 20.0,
    "drag_area_m2": 50.0,
    "air_density_kg_m3": 5.0,
    "normal_load_n": WHEEL_LIMITS["Fn"],
}
MIN_WHEELBASE_M = 0.1  #: m, below this no axle is behind another
#: theta_range must lie within this: mu_max = mu_s / theta from 20 x mu_s down to mu_s / 100
THETA_LIMITS = (0.05, 100.0)


@dataclass(frozen=True)
class WheelRadii:
    """Rolling radius per wheel, m."""

    fl: float
    fr: float
    rl: float
    rr: float

    def __post_init__(self) -> None:
        for name in ("fl", "fr", "rl", "rr"):
            value = getattr(self, name)
            if not (isinstance(value, float) and math.isfinite(value) and value > 0):
                raise ConfigError("wheel_radius_m", name, f"must be a number > 0, got {value!r}")
            if value > WHEEL_LIMITS["r"]:
                raise ConfigError(
                    "wheel_radius_m",
                    name,
                    f"must be at most {WHEEL_LIMITS['r']:g} m, got {value!r}",
                )


@dataclass(frozen=True)
class VehicleProfile:
    """A car (or the paper's laboratory wheel); SI units, names with units."""

    name: str
    mass_kg: float  #: kg, vehicle mass as driven (kerb + driver)
    wheel_radius_m: WheelRadii  #: m, rolling radius per wheel
    wheel_inertia_kg_m2: float  #: kg m^2, per wheel incl. brake disc and half shaft
    front_load_share: float  #: static share of the weight on the front axle, 0..1
    cg_height_m: float  #: m, centre of gravity above ground
    wheelbase_m: float  #: m
    drag_area_m2: float  #: m^2, Cd*A
    rolling_resistance: float  #: rolling resistance coefficient f_r
    driven_axle: DrivenAxle
    theta_range: tuple[float, float]  #: physical range of theta [lo, hi]
    tyre: TyreParams
    air_density_kg_m3: float = 1.2  #: kg/m^3
    #: N, per-wheel normal load of a test rig (the paper's wheel: 14 N on a 5 kg quarter mass);
    #: None for a car, whose loads follow from mass, gravity and the load share
    normal_load_n: float | None = None

    def __post_init__(self) -> None:
        require_signs(
            "profile",
            self,
            positive=(
                "mass_kg",
                "wheel_inertia_kg_m2",
                "cg_height_m",
                "wheelbase_m",
                "air_density_kg_m3",
            ),
            non_negative=("drag_area_m2", "rolling_resistance"),
        )
        if not 0.0 < self.front_load_share < 1.0:
            raise ConfigError("profile", "front_load_share", "must be in (0, 1)")
        require_at_most("profile", self, PROFILE_LIMITS)
        if self.wheelbase_m < MIN_WHEELBASE_M:
            raise ConfigError(
                "profile", "wheelbase_m", f"must be at least {MIN_WHEELBASE_M:g} m, got "
                f"{self.wheelbase_m!r}"
            )  # fmt: skip
        if self.rolling_resistance > 0.1:
            raise ConfigError("profile", "rolling_resistance", "must be <= 0.1 (a coefficient)")
        if len(self.theta_range) != 2 or not 0 < self.theta_range[0] < self.theta_range[1]:
            raise ConfigError("profile", "theta_range", "must be [lo, hi] with 0 < lo < hi")
        if not (THETA_LIMITS[0] <= self.theta_range[0] and self.theta_range[1] <= THETA_LIMITS[1]):
            raise ConfigError(
                "profile",
                "theta_range",
                f"must lie within [{THETA_LIMITS[0]:g}, {THETA_LIMITS[1]:g}] (mu_max = mu_s / "
                f"theta), got {list(self.theta_range)}",
            )
        if self.normal_load_n is not None and not self.normal_load_n > 0:
            raise ConfigError("profile", "normal_load_n", "must be > 0 or null")
        # the static loads, asked for per wheel and frame by the estimator: computed once
        # (not a field: no part of equality, repr or replace, which recomputes them)
        loads = {w: self._static_normal_load_n(w) for w in Wheel}
        object.__setattr__(self, "_static_loads", loads)

    def wheel_radius(self, wheel: Wheel) -> float:
        """Rolling radius of ``wheel``, m."""
        return float(getattr(self.wheel_radius_m, wheel.value))

    def axle_share(self, axle: Axle) -> float:
        return self.front_load_share if axle is Axle.FRONT else 1.0 - self.front_load_share

    def quarter_mass_kg(self, wheel: Wheel) -> float:
        """The mass that ``wheel`` carries at rest, kg."""
        return self.mass_kg * self.axle_share(wheel.axle) / 2.0

    def static_normal_load_n(self, wheel: Wheel) -> float:
        """Normal load on ``wheel`` at rest on level ground, N."""
        load: float = self._static_loads[wheel]  # type: ignore[attr-defined]
        return load

    def _static_normal_load_n(self, wheel: Wheel) -> float:
        if self.normal_load_n is not None:
            return self.normal_load_n
        return self.quarter_mass_kg(wheel) * GRAVITY_M_S2

    def normal_load_n_at(self, wheel: Wheel, accel_m_s2: float) -> float:
        """Normal load with the longitudinal load transfer of ``accel_m_s2`` (positive speeds
        up: load moves to the rear), N: ``m a h / l`` shared by the two wheels of an axle."""
        transfer_n = self.mass_kg * accel_m_s2 * self.cg_height_m / self.wheelbase_m / 2.0
        static: float = self._static_loads[wheel]  # type: ignore[attr-defined]
        return static - transfer_n if wheel in _FRONT_WHEELS else static + transfer_n

    def driven_wheels(self) -> tuple[Wheel, ...]:
        return tuple(w for w in Wheel if self.driven_axle.drives(w))

    def wheel_params(self, wheel: Wheel) -> VehicleParams:
        """The one-wheel LuGre parameters of ``wheel`` (r, J, quarter mass, static load)."""
        tyre = self.tyre
        return VehicleParams(
            sigma0=tyre.sigma0,
            sigma1=tyre.sigma1,
            sigma2=tyre.sigma2,
            mu_c=tyre.mu_c,
            mu_s=tyre.mu_s,
            v_s=tyre.v_s,
            L=tyre.L,
            r=self.wheel_radius(wheel),
            m=self.quarter_mass_kg(wheel),
            J=self.wheel_inertia_kg_m2,
            Fn=self.static_normal_load_n(wheel),
            kappa=tyre.kappa,
            sigma_omega=tyre.sigma_omega,
            sigma2_in_wheel_row=tyre.sigma2_in_wheel_row,
            abs_eps_m_s=tyre.abs_eps_m_s,
            abs_eps_rad_s=tyre.abs_eps_rad_s,
        )

    def mu_max(self, theta: float) -> float:
        return self.tyre.mu_s / theta


def _radii(value: Any, source: object) -> WheelRadii:
    key = "wheel_radius_m"
    if not isinstance(value, dict):
        raise ConfigError(source, key, "expected {front, rear} or {fl, fr, rl, rr}")
    keys = set(value)
    if keys == {"front", "rear"}:
        value = {
            "fl": value["front"],
            "fr": value["front"],
            "rl": value["rear"],
            "rr": value["rear"],
        }
    elif keys != {"fl", "fr", "rl", "rr"}:
        raise ConfigError(
            source, key, f"expected {{front, rear}} or {{fl, fr, rl, rr}}, got {sorted(keys)}"
        )
    try:
        return build(WheelRadii, value, source, key)
    except ConfigError as exc:
        item = exc.item if exc.item.startswith(key) else f"{key}.{exc.item.split('.')[-1]}"
        raise ConfigError(source, item, exc.problem) from None


def profile_from_mapping(mapping: Any, source: object = "vehicle profile") -> VehicleProfile:
    """Build a profile from a parsed YAML mapping; errors name ``source``, the key and why."""
    if not isinstance(mapping, dict):
        raise ConfigError(source, "<top level>", "expected a mapping")
    known = {f.name for f in dataclasses.fields(VehicleProfile)}
    for key in mapping:
        if key not in known:
            raise ConfigError(
                source, str(key), f"unknown key (expected one of: {', '.join(sorted(known))})"
            )
    required = [
        f.name
        for f in dataclasses.fields(VehicleProfile)
        if f.default is dataclasses.MISSING and f.default_factory is dataclasses.MISSING
    ]
    for key in required:
        if key not in mapping:
            raise ConfigError(source, key, "missing")
    values = dict(mapping)
    values["wheel_radius_m"] = _radii(mapping["wheel_radius_m"], source)
    axle = mapping["driven_axle"]
    try:
        values["driven_axle"] = DrivenAxle(axle)
    except ValueError:
        raise ConfigError(
            source, "driven_axle", f"expected front, rear or all, got {axle!r}"
        ) from None
    tyre = mapping["tyre"]
    values["tyre"] = _build_tyre(tyre, source)
    rest = {k: v for k, v in values.items() if k not in ("wheel_radius_m", "driven_axle", "tyre")}
    checked = build(_ScalarFields, rest, source)
    return _make(checked, values, source)


def _build_tyre(tyre: Any, source: object) -> TyreParams:
    try:
        return build(TyreParams, tyre, source, "tyre")
    except ConfigError as exc:
        item = exc.item if exc.item.startswith("tyre") else f"tyre.{exc.item}"
        raise ConfigError(source, item, exc.problem) from None


@dataclass(frozen=True)
class _ScalarFields:
    """The scalar keys of a profile, for type checking by :func:`build` before construction."""

    name: str
    mass_kg: float
    wheel_inertia_kg_m2: float
    front_load_share: float
    cg_height_m: float
    wheelbase_m: float
    drag_area_m2: float
    rolling_resistance: float
    theta_range: tuple[float, ...]
    air_density_kg_m3: float = 1.2
    normal_load_n: float | None = None


def _make(scalars: _ScalarFields, values: dict[str, Any], source: object) -> VehicleProfile:
    fields = {f.name: getattr(scalars, f.name) for f in dataclasses.fields(_ScalarFields)}
    if len(fields["theta_range"]) != 2:
        raise ConfigError(source, "theta_range", "must be [lo, hi]")
    fields["theta_range"] = (fields["theta_range"][0], fields["theta_range"][1])
    try:
        return VehicleProfile(
            wheel_radius_m=values["wheel_radius_m"],
            driven_axle=values["driven_axle"],
            tyre=values["tyre"],
            **fields,
        )
    except ConfigError as exc:
        raise ConfigError(source, exc.item, exc.problem) from None


def vehicle_profile_path(name_or_path: str | Path) -> Path:
    """A profile given as a path, or by name (``"compact_suv"``) from ``configs/vehicles/``."""
    return named_or_path(name_or_path, "vehicles", "vehicle profile")


def load_vehicle_profile(path: str | Path) -> VehicleProfile:
    """Load a vehicle profile from a path or a name in ``configs/vehicles/``."""
    resolved = vehicle_profile_path(path)
    return profile_from_mapping(load_yaml(resolved), resolved)
