"""Typed estimator configuration, and the registry that builds an estimator from it.

``kind`` (:class:`~roadest_can.estimators.kinds.EstimatorKind`) selects the estimator:
``change_ekf`` (the default, beyond the paper: theta as an EKF state with a CUSUM road-change
detector and an innovation-based noise estimate, :mod:`roadest_can.estimators.change_ekf`),
``pi_ekf`` (the paper's, with the sign-correct integral term by default), ``passivity`` (the
reconstructed baseline of the paper's ref. [1]), ``augmented_ekf`` (theta as a random-walk
state), ``adaptive_ekf`` (the augmented EKF with an innovation-driven theta process noise,
:mod:`roadest_can.estimators.adaptive_ekf`), all of one wheel and configured by
:class:`EstimatorConfig`; and ``vehicle_ekf``, the vehicle estimator of a whole car
(:mod:`roadest_can.vehicle.estimator`, configured by its ``VehicleEkfConfig``). One registry,
:data:`FACTORIES`, holds the factory of every kind; :func:`make_estimator` looks it up.

The settings every filter shares (the measurement noise, the model's process noise, theta's
start and bounds, observability and confidence) are :class:`EstimatorConfig`'s own fields; the
settings of one estimator are its group, a nested mapping named after it (``pi_ekf:``,
``augmented_ekf:``, ``adaptive_ekf:``, ``passivity:``, ``change:``). The flat keys of earlier
configs (``K_I``, ``q_theta``, ``adaptive_gate``, ...) are still read, into the groups that use
them (:data:`FLAT_KEYS`).

Every gain is rate independent: ``K_I`` is per the paper's 1 ms sample and scaled by the actual
measurement interval, process noises are continuous-time spectral densities, observer gains are
continuous-time. The same config therefore works at 1 kHz, 100 Hz or irregular rates.
"""

from __future__ import annotations

import dataclasses
import enum
import math
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, TypeVar, overload

from roadest_can.errors import ConfigError
from roadest_can.estimators.augmented_ekf import AugmentedEkf
from roadest_can.estimators.base import Estimator
from roadest_can.estimators.change_ekf import ChangeEkf
from roadest_can.estimators.consistency import ConsistencyMonitor
from roadest_can.estimators.ki_table import load_ki_table
from roadest_can.estimators.kinds import DEFAULT_KIND, ONE_WHEEL_KINDS, EstimatorKind
from roadest_can.estimators.passivity import PassivityObserver
from roadest_can.estimators.pi_ekf import PiEkf
from roadest_can.physics.params import VehicleParams
from roadest_can.resources import config_path
from roadest_can.typed_config import build, require_signs

if TYPE_CHECKING:  # the vehicle estimator is imported by its factory only (below)
    from roadest_can.vehicle.estimator import VehicleEkfConfig, VehicleEstimator
    from roadest_can.vehicle.profile import VehicleProfile

SOURCE = "estimator config"


#: every one-wheel kind's name, as written in a config
KINDS: tuple[str, ...] = tuple(kind.value for kind in ONE_WHEEL_KINDS)


class Sensitivity(enum.Enum):
    """The direction of the PI-EKF's integral term (``pi_ekf.sensitivity``)."""

    SIGNED = "signed"  #: the sign of d omega'/d theta at the estimate (sign-correct)
    PAPER = "paper"  #: eq. (19) of the paper literally, with the fixed ``paper_sign``


@dataclass(frozen=True)
class PiEkfGains:
    """Settings of ``pi_ekf`` (:mod:`roadest_can.estimators.pi_ekf`)."""

    K_I: float | None = None  #: per 1 ms sample, theta per rad/s; None: from ``ki_table``
    ki_table: str = "ki_table.yaml"  #: file in configs/ with K_I against R
    sensitivity: Sensitivity = Sensitivity.SIGNED  #: signed (default) or paper (eq. (19))
    paper_sign: float = -1.0  #: fixed direction of eq. (19) in "paper" mode (-1: braking works)
    sensitivity_knee: float = 10.0  #: rad/s^2 per theta: |d omega'/d theta| where d = 1/2
    q_theta: float = 0.003  #: 1/s, growth of the theta variance the PI-EKF reports

    def __post_init__(self) -> None:
        if self.K_I is not None and not (math.isfinite(self.K_I) and self.K_I > 0):
            raise ConfigError(SOURCE, "K_I", f"must be > 0 (or null for the table), got {self.K_I}")
        if self.paper_sign not in (-1.0, 1.0):
            raise ConfigError(SOURCE, "paper_sign", f"must be -1 or 1, got {self.paper_sign}")
        require_signs(SOURCE, self, positive=("sensitivity_knee",), non_negative=("q_theta",))

    def resolved_k_i(self, noise_variance: float) -> float:
        """``K_I``, or the tuned table's value for ``noise_variance`` (log-interpolated)."""
        if self.K_I is not None:
            return self.K_I
        return load_ki_table(config_path(self.ki_table)).k_i_for(noise_variance)


@dataclass(frozen=True)
class AugmentedEkfGains:
    """Settings of ``augmented_ekf`` (:mod:`roadest_can.estimators.augmented_ekf`)."""

    q_theta: float = 0.003  #: 1/s, random-walk density of theta
    p_theta0: float = 0.25  #: initial theta variance

    def __post_init__(self) -> None:
        require_signs(SOURCE, self, positive=("p_theta0",), non_negative=("q_theta",))


@dataclass(frozen=True)
class AdaptiveEkfGains(AugmentedEkfGains):
    """Settings of ``adaptive_ekf`` (:mod:`roadest_can.estimators.adaptive_ekf`): the augmented
    EKF's, and the inflation of ``q_theta`` by the normalised innovation."""

    gate: float = 4.0  #: normalised innovation level that inflates q_theta
    window_s: float = 0.05  #: s, averaging of the normalised innovation
    q_max: float = 0.5  #: 1/s, largest inflated q_theta

    def __post_init__(self) -> None:
        super().__post_init__()
        require_signs(SOURCE, self, positive=("window_s",), non_negative=("gate", "q_max"))


@dataclass(frozen=True)
class PassivityGains:
    """Gains of the reconstructed passivity observer (continuous time)."""

    l_omega: float = 5.0  #: 1/s, omega output injection
    l_v: float = 0.0  #: m/s^2 per rad/s, v output injection
    l_z: float = 0.0  #: m/s per rad/s, z output injection
    gamma: float = 1.0  #: theta adaptation gain, 1/(rad^2/s^3) (tuned at R = 0.1; 10 noise-free)

    def __post_init__(self) -> None:
        require_signs(SOURCE, self, positive=("l_omega", "gamma"))


@dataclass(frozen=True)
class ChangeEkfGains:
    """Settings of ``change_ekf`` (:mod:`roadest_can.estimators.change_ekf`)."""

    q_theta: float = 5e-3  #: 1/s, theta random-walk density between road changes
    p_theta0: float = 0.003  #: initial theta variance
    cusum_drift: float = 0.35  #: k, per measurement, in innovation standard deviations
    cusum_threshold: float = 20.0  #: h, CUSUM alarm level (ARL0 ~ 1e4 s at 1 kHz)
    jump_variance: float = 0.3  #: theta variance added at a detected road change
    p_theta_max: float = 0.003  #: theta variance where the random walk pauses
    noise_window_s: float = 2.0  #: s, averaging of the innovation-based R estimate (0: fixed R)

    def __post_init__(self) -> None:
        require_signs(
            SOURCE,
            self,
            positive=("p_theta0", "cusum_threshold", "p_theta_max"),
            non_negative=("q_theta", "cusum_drift", "jump_variance", "noise_window_s"),
        )


@dataclass(frozen=True)
class ConsistencyChecks:
    """Honesty of ``pi_ekf`` and ``change_ekf``: the chi-square gate of a wheel-speed innovation
    (:mod:`roadest_can.estimators.innovation`) and the consistency monitor of the gateway
    (:mod:`roadest_can.estimators.consistency`); equations in ``docs/estimators.md``."""

    gate_nis: float = (
        30.0  #: NIS above which a wheel speed is rejected (chi-square 1 dof; inf: off)
    )
    gate_max_s: float = 0.05  #: s of consecutive rejections after which samples pass again
    window_s: float = 1.0  #: s, exponential window of the monitor's NIS and innovation mean
    nis_limit: float = 3.0  #: time-averaged NIS above which the status is DEGRADED
    bias_limit: float = 50.0  #: chi-square(1) level of the innovation-mean test (DEGRADED above)
    hold_s: float = 5.0  #: s the status stays DEGRADED after a check last failed
    limit_margin: float = 0.01  #: theta within this fraction of a range bound rests on it


@dataclass(frozen=True)
class EstimatorConfig:
    """All settings of the one-wheel estimators; see ``docs/estimators.md`` for what each one
    does (the vehicle estimator's are ``VehicleEkfConfig``)."""

    kind: EstimatorKind = DEFAULT_KIND
    noise_variance: float = 0.1  #: R, (rad/s)^2, variance of the omega measurement
    q_c: tuple[float, ...] = (1e-6, 1e-4, 1e-10)  #: process noise density (v, omega, z) per s
    p0: tuple[float, ...] = (1.0, 0.1, 1e-4)  #: initial variances (v, omega, z)
    theta0: float = 1.0  #: initial theta (dry)
    theta_bounds: tuple[float, ...] = (0.3, 4.0)  #: theta is clamped to this interval
    observability_threshold: float = 0.5  #: rad/s^2 per theta: below, theta is held
    reset_hold_s: float = 0.3  #: s after a reset with theta held (v = r*omega is a guess)
    theta_std_ref: float = 0.2  #: theta_std at which confidence is halved
    observability_tau_s: float = 0.2  #: s, smoothing of the observability in the confidence
    max_substep_s: float = 1e-3  #: s, longest integration substep
    pi_ekf: PiEkfGains = field(default_factory=PiEkfGains)
    augmented_ekf: AugmentedEkfGains = field(default_factory=AugmentedEkfGains)
    adaptive_ekf: AdaptiveEkfGains = field(default_factory=AdaptiveEkfGains)
    passivity: PassivityGains = field(default_factory=PassivityGains)
    change: ChangeEkfGains = field(default_factory=ChangeEkfGains)
    consistency: ConsistencyChecks = field(default_factory=ConsistencyChecks)

    def __post_init__(self) -> None:
        if self.kind.is_vehicle:
            raise ConfigError(
                SOURCE, "kind", f"{self.kind.value} is the vehicle estimator's (VehicleEkfConfig)"
            )
        require_signs(
            SOURCE,
            self,
            positive=(
                "noise_variance",
                "theta0",
                "theta_std_ref",
                "observability_tau_s",
                "max_substep_s",
            ),
            non_negative=("observability_threshold", "reset_hold_s"),
        )
        for key, n in (("q_c", 3), ("p0", 3), ("theta_bounds", 2)):
            value = getattr(self, key)
            if len(value) != n:
                raise ConfigError(SOURCE, key, f"expected {n} numbers, got {len(value)}")
        if any(q < 0 for q in self.q_c):
            raise ConfigError(SOURCE, "q_c", "must be >= 0")
        if any(q <= 0 for q in self.p0):
            raise ConfigError(SOURCE, "p0", "variances must be > 0")
        lo, hi = self.theta_bounds
        if not 0 < lo < hi:
            raise ConfigError(
                SOURCE, "theta_bounds", f"need 0 < low < high, got {self.theta_bounds}"
            )
        if not lo <= self.theta0 <= hi:
            raise ConfigError(SOURCE, "theta0", f"{self.theta0} outside theta_bounds")
        checks = self.consistency
        for key in ("gate_nis", "window_s", "nis_limit", "bias_limit"):
            if not getattr(checks, key) > 0:  # inf allowed: that check off
                raise ConfigError(SOURCE, f"consistency.{key}", "must be > 0")
        for key in ("gate_max_s", "hold_s"):
            if not (getattr(checks, key) >= 0 and math.isfinite(getattr(checks, key))):
                raise ConfigError(SOURCE, f"consistency.{key}", "must be a finite number >= 0")
        if not 0.0 <= checks.limit_margin < 0.5:
            raise ConfigError(SOURCE, "consistency.limit_margin", "must be in [0, 0.5)")

    @classmethod
    def from_mapping(
        cls, mapping: Any, source: object = SOURCE, prefix: str = ""
    ) -> EstimatorConfig:
        """Build from a parsed YAML mapping (flat keys of earlier configs included:
        :data:`FLAT_KEYS`); errors name ``source``, the key as written and the problem."""
        grouped, written = _group_flat_keys(mapping, source, prefix)
        try:
            return build(cls, grouped, source, prefix)
        except ConfigError as exc:
            if exc.item not in written:
                raise
            raise ConfigError(exc.source, written[exc.item], exc.problem) from None

    def resolved_k_i(self) -> float:
        """The PI-EKF's ``K_I`` at this config's ``noise_variance``."""
        return self.pi_ekf.resolved_k_i(self.noise_variance)

    def with_pi_ekf(self, **changes: Any) -> EstimatorConfig:
        """A copy with ``changes`` to the ``pi_ekf`` group (``K_I=...``, ``sensitivity=...``)."""
        return dataclasses.replace(self, pi_ekf=dataclasses.replace(self.pi_ekf, **changes))


#: flat keys of earlier configs -> the group keys they set (every estimator that read them)
FLAT_KEYS: dict[str, tuple[str, ...]] = {
    "K_I": ("pi_ekf.K_I",),
    "ki_table": ("pi_ekf.ki_table",),
    "sensitivity": ("pi_ekf.sensitivity",),
    "paper_sign": ("pi_ekf.paper_sign",),
    "sensitivity_knee": ("pi_ekf.sensitivity_knee",),
    "q_theta": ("pi_ekf.q_theta", "augmented_ekf.q_theta", "adaptive_ekf.q_theta"),
    "p_theta0": ("augmented_ekf.p_theta0", "adaptive_ekf.p_theta0"),
    "adaptive_gate": ("adaptive_ekf.gate",),
    "adaptive_window_s": ("adaptive_ekf.window_s",),
    "adaptive_q_max": ("adaptive_ekf.q_max",),
}


def _group_flat_keys(mapping: Any, source: object, prefix: str) -> tuple[Any, dict[str, str]]:
    """``mapping`` with its flat keys moved into their groups, and ``{group key: key as
    written}`` for the error messages. A key given both ways is an error."""
    if not isinstance(mapping, dict) or not any(key in FLAT_KEYS for key in mapping):
        return mapping, {}
    at = f"{prefix}." if prefix else ""
    grouped = {k: v for k, v in mapping.items() if k not in FLAT_KEYS}
    written: dict[str, str] = {}
    for key, targets in FLAT_KEYS.items():
        if key not in mapping:
            continue
        for target in targets:
            group, name = target.split(".")
            section = grouped.get(group)
            if section is None:
                section = {}
            if not isinstance(section, dict):
                continue  # build reports the group that is not a mapping
            section = dict(section)
            if name in section:
                raise ConfigError(source, f"{at}{key}", f"given twice: also as {at}{target}")
            section[name] = mapping[key]
            grouped[group] = section
            written[f"{at}{target}"] = f"{at}{key}"
    return grouped, written


# -- the registry: estimator kind -> factory -------------------------------------------------------
#: a one-wheel estimator's factory: its config and the wheel's parameters
OneWheelFactory = Callable[[EstimatorConfig, VehicleParams], Estimator]
#: the vehicle estimator's factory: its config and the car's profile
VehicleFactory = Callable[["VehicleEkfConfig", "VehicleProfile"], "VehicleEstimator"]
Factory = OneWheelFactory | VehicleFactory
#: the factory of every kind, the vehicle estimator's included (as cantools' ``factory()``
#: picks a conversion class); :func:`make_estimator` looks it up
FACTORIES: dict[EstimatorKind, Factory] = {}
_F = TypeVar("_F", OneWheelFactory, VehicleFactory)


def register(kind: EstimatorKind) -> Callable[[_F], _F]:
    """Decorator: ``factory`` builds the estimators of ``kind``."""

    def add(factory: _F) -> _F:
        FACTORIES[kind] = factory
        return factory

    return add


def make_monitor(config: EstimatorConfig, theta_bounds: tuple[float, float]) -> ConsistencyMonitor:
    """The gateway's consistency monitor for an estimator clamped to ``theta_bounds``."""
    c = config.consistency
    return ConsistencyMonitor(
        theta_bounds,
        window_s=c.window_s,
        nis_limit=c.nis_limit,
        bias_limit=c.bias_limit,
        hold_s=c.hold_s,
        limit_margin=c.limit_margin,
        gate_nis=c.gate_nis,
    )


def physical_theta_bounds(
    config: EstimatorConfig, theta_range: tuple[float, float] | None, source: object = SOURCE
) -> EstimatorConfig:
    """``config`` with theta clamped to the vehicle profile's physical ``theta_range`` as well:
    the intersection of ``theta_bounds`` and that range (ConfigError if they do not overlap)."""
    if theta_range is None:
        return config
    lo = max(config.theta_bounds[0], theta_range[0])
    hi = min(config.theta_bounds[1], theta_range[1])
    if not lo < hi:
        raise ConfigError(
            source,
            "theta_bounds",
            f"{config.theta_bounds} does not overlap the vehicle's theta_range {theta_range}",
        )
    theta0 = min(max(config.theta0, lo), hi)
    return dataclasses.replace(config, theta_bounds=(lo, hi), theta0=theta0)


@overload
def make_estimator(config: EstimatorConfig, plant: VehicleParams) -> Estimator: ...
@overload
def make_estimator(config: VehicleEkfConfig, plant: VehicleProfile) -> VehicleEstimator: ...
def make_estimator(
    config: EstimatorConfig | VehicleEkfConfig, plant: VehicleParams | VehicleProfile
) -> Estimator | VehicleEstimator:
    """The estimator selected by ``config.kind``, with its settings: a one-wheel estimator of
    the wheel ``plant`` (:class:`VehicleParams`), or the vehicle estimator of the car
    ``plant`` (``VehicleProfile``)."""
    factory: Callable[..., Estimator | VehicleEstimator] = FACTORIES[config.kind]
    return factory(config, plant)


def _common(c: EstimatorConfig) -> dict[str, Any]:
    """Keyword arguments every estimator takes."""
    return {
        "theta0": c.theta0,
        "theta_bounds": (c.theta_bounds[0], c.theta_bounds[1]),
        "observability_threshold": c.observability_threshold,
        "theta_std_ref": c.theta_std_ref,
        "max_substep_s": c.max_substep_s,
        "reset_hold_s": c.reset_hold_s,
    }


def _ekf_common(c: EstimatorConfig) -> dict[str, Any]:
    """Keyword arguments of the filters on the model's three states (all but passivity)."""
    return {
        "noise_variance": c.noise_variance,
        "q_c": (c.q_c[0], c.q_c[1], c.q_c[2]),
        "p0": (c.p0[0], c.p0[1], c.p0[2]),
        "observability_tau_s": c.observability_tau_s,
        **_common(c),
    }


@register(EstimatorKind.PI_EKF)
def _pi_ekf(c: EstimatorConfig, params: VehicleParams) -> Estimator:
    g = c.pi_ekf
    # eq. (19) literally ("paper") is the paper's filter, gate included: none (its fixed sign
    # diverges under traction, and the paper's figures show that divergence as it was)
    gate_nis = math.inf if g.sensitivity is Sensitivity.PAPER else c.consistency.gate_nis
    return PiEkf(
        params,
        k_i=c.resolved_k_i(),
        sensitivity=g.sensitivity.value,
        paper_sign=g.paper_sign,
        sensitivity_knee=g.sensitivity_knee,
        q_theta=g.q_theta,
        gate_nis=gate_nis,
        gate_max_s=c.consistency.gate_max_s,
        **_ekf_common(c),
    )


@register(EstimatorKind.PASSIVITY)
def _passivity(c: EstimatorConfig, params: VehicleParams) -> Estimator:
    g = c.passivity
    return PassivityObserver(
        params, l_omega=g.l_omega, l_v=g.l_v, l_z=g.l_z, gamma=g.gamma, **_common(c)
    )


@register(EstimatorKind.AUGMENTED_EKF)
def _augmented_ekf(c: EstimatorConfig, params: VehicleParams) -> Estimator:
    g = c.augmented_ekf
    return AugmentedEkf(params, q_theta=g.q_theta, p_theta0=g.p_theta0, **_ekf_common(c))


@register(EstimatorKind.ADAPTIVE_EKF)
def _adaptive_ekf(c: EstimatorConfig, params: VehicleParams) -> Estimator:
    from roadest_can.estimators.adaptive_ekf import AdaptiveEkf

    g = c.adaptive_ekf
    return AdaptiveEkf(
        params,
        gate=g.gate,
        window_s=g.window_s,
        q_max=g.q_max,
        q_theta=g.q_theta,
        p_theta0=g.p_theta0,
        **_ekf_common(c),
    )


@register(EstimatorKind.CHANGE_EKF)
def _change_ekf(c: EstimatorConfig, params: VehicleParams) -> Estimator:
    g = c.change
    return ChangeEkf(
        params,
        q_theta=g.q_theta,
        p_theta0=g.p_theta0,
        cusum_drift=g.cusum_drift,
        cusum_threshold=g.cusum_threshold,
        jump_variance=g.jump_variance,
        p_theta_max=g.p_theta_max,
        noise_window_s=g.noise_window_s,
        gate_nis=c.consistency.gate_nis,
        gate_max_s=c.consistency.gate_max_s,
        **_ekf_common(c),
    )


@register(EstimatorKind.VEHICLE_EKF)
def _vehicle_ekf(c: VehicleEkfConfig, profile: VehicleProfile) -> VehicleEstimator:
    from roadest_can.vehicle.estimator import VehicleEstimator

    return VehicleEstimator(profile, c)
