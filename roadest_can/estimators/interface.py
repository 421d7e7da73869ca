"""The estimator interface: what the gateway, the ECU and the experiments may rely on.

Every estimator is driven by timestamps handed in by the caller (never the clock): ``predict(t_s,
torque_nm)`` propagates the model from ``t_s`` of the last call to ``t_s`` with the torque held,
``update(t_s, omega_rad_s)`` predicts to ``t_s`` if needed and corrects with a wheel-speed
measurement. A bad number (NaN, inf, time going backwards) raises
:class:`~roadest_can.errors.InvalidInputError` and changes nothing.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any, Protocol, runtime_checkable

import numpy as np

if TYPE_CHECKING:
    from roadest_can.physics.params import VehicleParams


@runtime_checkable
class Estimator(Protocol):
    """What the gateway, the ECU and the experiments may rely on."""

    name: str  #: the config ``kind`` ("pi_ekf", "passivity", ...)

    @property
    def t_s(self) -> float: ...  # time of the current estimate [s]

    def reset(
        self, t_s: float, omega_rad_s: float, theta: float | None = None, v_m_s: float | None = None
    ) -> None: ...

    def predict(self, t_s: float, torque_nm: float) -> None: ...

    def update(self, t_s: float, omega_rad_s: float) -> None: ...

    @property
    def x(self) -> np.ndarray: ...  # (3,) copy: v [m/s], omega [rad/s], z [m]

    @property
    def state(self) -> tuple[float, float, float]: ...  # x as floats, without an array

    @property
    def P(self) -> np.ndarray: ...  # (3, 3) state covariance

    @property
    def theta(self) -> float: ...

    @property
    def theta_std(self) -> float: ...

    @property
    def innovation(self) -> float: ...  # last y - h(x_prior) [rad/s]

    @property
    def confidence(self) -> float: ...  # 0 (no idea) .. 1 (converged and observable)

    @property
    def observable(self) -> bool: ...  # is theta being corrected right now

    def snapshot(self) -> dict[str, Any]: ...

    def restore(self, snapshot: dict[str, Any]) -> None: ...


@runtime_checkable
class DiagnosedEstimator(Estimator, Protocol):
    """An estimator that reports its last wheel-speed update's statistics (``pi_ekf``,
    ``change_ekf``; :mod:`roadest_can.estimators.innovation`): what the gateway's chi-square
    gate counter and consistency monitor read."""

    @property
    def innovation_variance(self) -> float: ...  # S of the last update [(rad/s)^2]

    @property
    def nis(self) -> float: ...  # e^2 / S of the last update

    @property
    def gated(self) -> bool: ...  # the last sample failed the chi-square gate


class ResetSettings(Protocol):
    """What a one-wheel estimator's ``reset`` reads of it
    (:func:`roadest_can.estimators.base.reset_values`): the wheel, theta's start and bounds."""

    @property
    def params(self) -> VehicleParams: ...  # the wheel: its radius r [m] gives v = r*omega

    @property
    def theta0(self) -> float: ...  # theta of a reset without one

    @property
    def theta_bounds(self) -> tuple[float, float]: ...  # theta is clamped to these
