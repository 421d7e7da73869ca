"""Vehicle (one-wheel LuGre) parameters as a typed, validated config object."""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from roadest_can.errors import ConfigError
from roadest_can.resources import config_path
from roadest_can.typed_config import require_at_most, require_signs
from roadest_can.yamlfile import load_yaml

#: upper limits of the LuGre tyre figures (per unit normal load), far beyond any tyre: the paper's
#: sigma0 is 40 1/m, a passenger tyre's some hundreds; mu above 5 is no road; a contact patch of
#: metres no tyre. Above them the model overflows or fits anything (issue 13's hostile profiles).
TYRE_LIMITS: dict[str, float] = {
    "sigma0": 1.0e5,  # 1/m
    "sigma1": 1.0e3,  # s/m
    "sigma2": 10.0,  # s/m
    "mu_c": 5.0,
    "mu_s": 5.0,
    "v_s": 1.0e3,  # m/s
    "L": 2.0,  # m
    "kappa": 10.0,
    "sigma_omega": 1.0e3,  # N m s/rad
}
#: upper limits of one wheel's figures (radius, quarter mass, inertia, normal load)
WHEEL_LIMITS: dict[str, float] = {
    "r": 2.0,  # m: the largest mining-truck tyres
    "m": 25_000.0,  # kg: a quarter of a 100 t vehicle
    "J": 1.0e3,  # kg m^2
    "Fn": 1.0e6,  # N
}


@dataclass(frozen=True)
class VehicleParams:
    """Parameters of eq. (3)-(7); see ``configs/vehicle.yaml`` for the source of each number."""

    sigma0: float = 40.0  #: 1/m, bristle stiffness
    sigma1: float = 4.9487  #: s/m, bristle damping (Table 1's 49487 lost its decimal point)
    sigma2: float = 0.0018  #: s/m, viscous relative damping
    mu_c: float = 0.5  #: Coulomb friction coefficient
    mu_s: float = 0.9  #: static friction coefficient
    v_s: float = 12.5  #: m/s, Stribeck velocity
    L: float = 0.25  #: m, contact patch length
    r: float = 0.25  #: m, wheel radius
    m: float = 5.0  #: kg, quarter-vehicle mass
    J: float = 0.2344  #: kg m^2, wheel inertia
    Fn: float = 14.0  #: N, normal load
    kappa: float = 1.1  #: Deur's lumped-model factor
    sigma_omega: float = 0.0  #: N m s/rad, viscous wheel friction (not in Table 1)
    sigma2_in_wheel_row: bool = False  #: False: eq. (7) as printed; True: F of eq. (3) in both rows
    abs_eps_m_s: float = 1.0e-4  #: m/s, smoothing of |v_r|
    abs_eps_rad_s: float = 1.0e-3  #: rad/s, smoothing of |omega|

    def __post_init__(self) -> None:
        for field in dataclasses.fields(self):
            value = getattr(self, field.name)
            if field.type in ("float", float):
                if not isinstance(value, (int, float)) or isinstance(value, bool):
                    raise ConfigError(
                        "vehicle params", field.name, f"expected a number, got {value!r}"
                    )
                if not math.isfinite(value):
                    raise ConfigError("vehicle params", field.name, f"not finite: {value!r}")
        positive = ("sigma0", "sigma1", "mu_c", "mu_s", "v_s", "L", "r", "m", "J", "Fn", "kappa")
        require_signs(
            "vehicle params",
            self,
            positive=(*positive, "abs_eps_m_s", "abs_eps_rad_s"),
            non_negative=("sigma2", "sigma_omega"),
        )
        if self.mu_s < self.mu_c:
            raise ConfigError("vehicle params", "mu_s", "must be >= mu_c")
        require_at_most("vehicle params", self, {**TYRE_LIMITS, **WHEEL_LIMITS})

    def mu_max(self, theta: float) -> float:
        """Peak friction coefficient implied by theta (LuGre's steady state peaks at mu_s/theta)."""
        return self.mu_s / theta

    @classmethod
    def from_mapping(cls, mapping: Any, source: object = "vehicle params") -> VehicleParams:
        if not isinstance(mapping, dict):
            raise ConfigError(source, "<top level>", "expected a mapping of parameter names")
        known = {f.name for f in dataclasses.fields(cls)}
        unknown = sorted(set(mapping) - known)
        if unknown:
            raise ConfigError(source, unknown[0], f"unknown parameter (known: {sorted(known)})")
        try:
            return cls(**mapping)
        except ConfigError as exc:
            raise ConfigError(source, exc.item, exc.problem) from None


def load_vehicle_params(path: str | Path | None = None) -> VehicleParams:
    """Load ``configs/vehicle.yaml`` (or ``path``)."""
    path = Path(path) if path is not None else config_path("vehicle.yaml")
    mapping = load_yaml(path)
    return VehicleParams.from_mapping(mapping, path)
