"""The estimator kinds (``estimator.kind`` of a gateway config): one enum for every estimator.

Its own module, importing nothing, so that both typed configs use it: the one-wheel estimators'
(:class:`~roadest_can.estimators.config.EstimatorConfig`) and the vehicle estimator's
(:class:`~roadest_can.vehicle.estimator.VehicleEkfConfig`). The registry from a kind to its
factory is :data:`roadest_can.estimators.config.FACTORIES`.
"""

from __future__ import annotations

import enum


class EstimatorKind(enum.Enum):
    """Every estimator, by the name a config gives it (``estimator.kind``)."""

    CHANGE_EKF = "change_ekf"  #: the default (docs/results/README.md, "Beyond the paper")
    PI_EKF = "pi_ekf"  #: the paper's PI-EKF
    PASSIVITY = "passivity"  #: the reconstructed passivity observer of the paper's ref. [1]
    AUGMENTED_EKF = "augmented_ekf"  #: theta as a random-walk fourth state
    ADAPTIVE_EKF = "adaptive_ekf"  #: the augmented EKF with an innovation-driven q_theta
    #: the vehicle estimator (roadest_can/vehicle/): four wheel speeds, acceleration, brake and
    #: drive force of a car's own bus, through a vehicle signal map
    VEHICLE_EKF = "vehicle_ekf"

    @property
    def is_vehicle(self) -> bool:
        """Runs on a whole car (a vehicle signal map, ``VehicleCore``), not on one wheel."""
        return self is EstimatorKind.VEHICLE_EKF


#: the estimator a config without ``kind`` runs: the one with the best measured theta ISE on
#: every comparison scenario (``roadest-can paper``, docs/results/README.md)
DEFAULT_KIND = EstimatorKind.CHANGE_EKF
#: the kinds of one wheel (``EstimatorConfig``; the gateway's ``GatewayCore``)
ONE_WHEEL_KINDS: tuple[EstimatorKind, ...] = tuple(k for k in EstimatorKind if not k.is_vehicle)
