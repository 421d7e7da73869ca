"""Typed estimator configuration and the factory that builds an estimator from it.

``kind`` selects the estimator: ``pi_ekf`` (the paper's, with the sign-correct integral term by
default), ``passivity`` (the reconstructed baseline of the paper's ref. [1]), ``augmented_ekf``
(theta as a random-walk state) and ``adaptive_ekf`` (beyond the paper: the augmented EKF with an
innovation-driven theta process noise, see :mod:`roadest_can.estimators.adaptive_ekf`) and
``change_ekf`` (beyond the paper: augmented EKF with a CUSUM road-change detector and an
innovation-based noise estimate, :mod:`roadest_can.estimators.change_ekf`).

Every gain is rate independent: ``K_I`` is per the paper's 1 ms sample and scaled by the actual
measurement interval, process noises are continuous-time spectral densities, observer gains are
continuous-time. The same config therefore works at 1 kHz, 100 Hz or irregular rates.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from typing import Any

from roadest_can.errors import ConfigError
from roadest_can.estimators.augmented_ekf import AugmentedEkf
from roadest_can.estimators.base import Estimator
from roadest_can.estimators.change_ekf import ChangeEkf
from roadest_can.estimators.consistency import ConsistencyMonitor
from roadest_can.estimators.passivity import PassivityObserver
from roadest_can.estimators.pi_ekf import PiEkf
from roadest_can.physics.params import VehicleParams
from roadest_can.resources import config_path
from roadest_can.typed_config import build

KINDS = ("pi_ekf", "passivity", "augmented_ekf", "adaptive_ekf", "change_ekf")
SENSITIVITIES = ("signed", "paper")
SOURCE = "estimator config"


@dataclass(frozen=True)
class PassivityGains:
    """Gains of the reconstructed passivity observer (continuous time)."""

    l_omega: float = 5.0  #: 1/s, omega output injection
    l_v: float = 0.0  #: m/s^2 per rad/s, v output injection
    l_z: float = 0.0  #: m/s per rad/s, z output injection
    gamma: float = 1.0  #: theta adaptation gain, 1/(rad^2/s^3) (tuned at R = 0.1; 10 noise-free)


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
    """All estimator settings; see ``docs/estimators.md`` for what each one does."""

    kind: str = "pi_ekf"
    noise_variance: float = 0.1  #: R, (rad/s)^2, variance of the omega measurement
    K_I: float | None = None  #: per 1 ms sample, theta per rad/s; None: from ``ki_table``
    ki_table: str = "ki_table.yaml"  #: file in configs/ with K_I against R
    sensitivity: str = "signed"  #: "signed" (sign-correct, default) or "paper" (eq. (19) literally)
    paper_sign: float = -1.0  #: fixed direction of eq. (19) in "paper" mode (-1: braking works)
    q_c: tuple[float, ...] = (1e-6, 1e-4, 1e-10)  #: process noise density (v, omega, z) per s
    p0: tuple[float, ...] = (1.0, 0.1, 1e-4)  #: initial variances (v, omega, z)
    theta0: float = 1.0  #: initial theta (dry)
    theta_bounds: tuple[float, ...] = (0.3, 4.0)  #: theta is clamped to this interval
    q_theta: float = 0.003  #: 1/s, random-walk density of theta (augmented EKF, PI variance)
    p_theta0: float = 0.25  #: initial theta variance (augmented/adaptive EKF)
    sensitivity_knee: float = 10.0  #: rad/s^2 per theta: |d omega'/d theta| where d = 1/2
    observability_threshold: float = 0.5  #: rad/s^2 per theta: below, theta is held
    reset_hold_s: float = 0.3  #: s after a reset with theta held (v = r*omega is a guess)
    theta_std_ref: float = 0.2  #: theta_std at which confidence is halved
    observability_tau_s: float = 0.2  #: s, smoothing of the observability in the confidence
    max_substep_s: float = 1e-3  #: s, longest integration substep
    adaptive_gate: float = 4.0  #: adaptive_ekf: normalised innovation level that inflates q_theta
    adaptive_window_s: float = 0.05  #: adaptive_ekf: s, averaging of the normalised innovation
    adaptive_q_max: float = 0.5  #: adaptive_ekf: 1/s, largest inflated q_theta
    passivity: PassivityGains = field(default_factory=PassivityGains)
    change: ChangeEkfGains = field(default_factory=ChangeEkfGains)
    consistency: ConsistencyChecks = field(default_factory=ConsistencyChecks)

    def __post_init__(self) -> None:
        if self.kind not in KINDS:
            raise ConfigError(SOURCE, "kind", f"{self.kind!r} is not one of {KINDS}")
        if self.sensitivity not in SENSITIVITIES:
            raise ConfigError(SOURCE, "sensitivity", f"{self.sensitivity!r} not in {SENSITIVITIES}")
        positive: tuple[str, ...] = (
            "noise_variance",
            "theta0",
            "p_theta0",
            "sensitivity_knee",
            "theta_std_ref",
        )
        positive += ("observability_tau_s", "max_substep_s", "adaptive_window_s")
        for key in positive:
            if not getattr(self, key) > 0:
                raise ConfigError(SOURCE, key, f"must be > 0, got {getattr(self, key)!r}")
        for key in (
            "q_theta",
            "observability_threshold",
            "reset_hold_s",
            "adaptive_gate",
            "adaptive_q_max",
        ):
            if not getattr(self, key) >= 0:
                raise ConfigError(SOURCE, key, f"must be >= 0, got {getattr(self, key)!r}")
        if self.K_I is not None and not (math.isfinite(self.K_I) and self.K_I > 0):
            raise ConfigError(SOURCE, "K_I", f"must be > 0 (or null for the table), got {self.K_I}")
        if self.paper_sign not in (-1.0, 1.0):
            raise ConfigError(SOURCE, "paper_sign", f"must be -1 or 1, got {self.paper_sign}")
        for key, n, lower in (("q_c", 3, 0.0), ("p0", 3, None), ("theta_bounds", 2, None)):
            value = getattr(self, key)
            if len(value) != n:
                raise ConfigError(SOURCE, key, f"expected {n} numbers, got {len(value)}")
            if lower is not None and any(q < lower for q in value):
                raise ConfigError(SOURCE, key, "must be >= 0")
        if any(q <= 0 for q in self.p0):
            raise ConfigError(SOURCE, "p0", "variances must be > 0")
        lo, hi = self.theta_bounds
        if not 0 < lo < hi:
            raise ConfigError(
                SOURCE, "theta_bounds", f"need 0 < low < high, got {self.theta_bounds}"
            )
        if not lo <= self.theta0 <= hi:
            raise ConfigError(SOURCE, "theta0", f"{self.theta0} outside theta_bounds")
        gains = self.passivity
        for key in ("l_omega", "gamma"):
            if not getattr(gains, key) > 0:
                raise ConfigError(SOURCE, f"passivity.{key}", "must be > 0")
        change = self.change
        for key in ("p_theta0", "cusum_threshold", "p_theta_max"):
            if not getattr(change, key) > 0:
                raise ConfigError(SOURCE, f"change.{key}", "must be > 0")
        for key in ("q_theta", "cusum_drift", "jump_variance", "noise_window_s"):
            if not getattr(change, key) >= 0:
                raise ConfigError(SOURCE, f"change.{key}", "must be >= 0")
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
    def from_mapping(cls, mapping: Any, source: object = SOURCE) -> EstimatorConfig:
        """Build from a parsed YAML mapping; errors name ``source``, the key and the problem."""
        try:
            return build(cls, mapping, source)
        except ConfigError as exc:
            if exc.source == SOURCE and str(source) != SOURCE:
                raise ConfigError(source, exc.item, exc.problem) from None
            raise

    def resolved_k_i(self) -> float:
        """``K_I``, or the tuned table's value for ``noise_variance`` (log-interpolated)."""
        if self.K_I is not None:
            return self.K_I
        from roadest_can.experiments.ki_table import load_ki_table  # data file, read on demand

        return load_ki_table(config_path(self.ki_table)).k_i_for(self.noise_variance)


def make_monitor(config: EstimatorConfig, theta_bounds: tuple[float, float]) -> ConsistencyMonitor:
    """The gateway's consistency monitor for an estimator clamped to ``theta_bounds``."""
    c = config.consistency
    return ConsistencyMonitor(
        theta_bounds, window_s=c.window_s, nis_limit=c.nis_limit, bias_limit=c.bias_limit,
        hold_s=c.hold_s, limit_margin=c.limit_margin, gate_nis=c.gate_nis,
    )  # fmt: skip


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
        raise ConfigError(source, "theta_bounds",
                          f"{config.theta_bounds} does not overlap the vehicle's theta_range "
                          f"{theta_range}")  # fmt: skip
    theta0 = min(max(config.theta0, lo), hi)
    return replace(config, theta_bounds=(lo, hi), theta0=theta0)


def make_estimator(config: EstimatorConfig, params: VehicleParams) -> Estimator:
    """The estimator selected by ``config.kind``."""
    c = config
    common: dict[str, Any] = {
        "theta0": c.theta0,
        "theta_bounds": (c.theta_bounds[0], c.theta_bounds[1]),
        "observability_threshold": c.observability_threshold,
        "theta_std_ref": c.theta_std_ref,
        "max_substep_s": c.max_substep_s,
        "reset_hold_s": c.reset_hold_s,
    }
    q_c = (c.q_c[0], c.q_c[1], c.q_c[2])
    p0 = (c.p0[0], c.p0[1], c.p0[2])
    if c.kind == "pi_ekf":
        # eq. (19) literally ("paper") is the paper's filter, gate included: none (its fixed sign
        # diverges under traction, and the paper's figures show that divergence as it was)
        paper_gate = math.inf if c.sensitivity == "paper" else c.consistency.gate_nis
        return PiEkf(
            params, noise_variance=c.noise_variance, k_i=c.resolved_k_i(), q_c=q_c, p0=p0,
            sensitivity=c.sensitivity, paper_sign=c.paper_sign, sensitivity_knee=c.sensitivity_knee,
            q_theta=c.q_theta, observability_tau_s=c.observability_tau_s,
            gate_nis=paper_gate, gate_max_s=c.consistency.gate_max_s, **common,
        )  # fmt: skip
    if c.kind == "passivity":
        g = c.passivity
        return PassivityObserver(
            params, l_omega=g.l_omega, l_v=g.l_v, l_z=g.l_z, gamma=g.gamma, **common
        )
    ekf_args: dict[str, Any] = {
        "noise_variance": c.noise_variance, "q_c": q_c, "q_theta": c.q_theta, "p0": p0,
        "p_theta0": c.p_theta0, "observability_tau_s": c.observability_tau_s, **common,
    }  # fmt: skip
    if c.kind == "augmented_ekf":
        return AugmentedEkf(params, **ekf_args)
    if c.kind == "change_ekf":
        cg = c.change
        return ChangeEkf(
            params, noise_variance=c.noise_variance, q_c=q_c, q_theta=cg.q_theta, p0=p0,
            p_theta0=cg.p_theta0, cusum_drift=cg.cusum_drift, cusum_threshold=cg.cusum_threshold,
            jump_variance=cg.jump_variance, p_theta_max=cg.p_theta_max,
            noise_window_s=cg.noise_window_s, observability_tau_s=c.observability_tau_s,
            gate_nis=c.consistency.gate_nis, gate_max_s=c.consistency.gate_max_s, **common,
        )  # fmt: skip
    from roadest_can.estimators.adaptive_ekf import AdaptiveEkf

    return AdaptiveEkf(
        params, gate=c.adaptive_gate, window_s=c.adaptive_window_s, q_max=c.adaptive_q_max,
        **ekf_args,
    )  # fmt: skip
