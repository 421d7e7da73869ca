"""Road classes from the peak friction coefficient ``mu_max = mu_s / theta``.

The thresholds live here and only here: the vehicle estimator, the RoadEstimate/RoadCondition
signals of ``dbc/roadest.dbc`` and the scorer all classify through :func:`classify_mu`.
Typical peak friction (Rajamani, *Vehicle Dynamics and Control*, 2nd ed., ch. 13; Pacejka-based
tables): dry asphalt 0.9-1.2, wet asphalt 0.5-0.8, packed snow 0.2-0.4, ice 0.05-0.2. The
boundaries sit between those bands.
"""

from __future__ import annotations

import enum


class RoadClass(enum.Enum):
    """The four road classes; the value is the code sent on the bus (``road_class`` signal)."""

    DRY = 0
    WET = 1
    SNOW = 2
    ICE = 3

    @property
    def mu_band(self) -> tuple[float, float]:
        """``[lo, hi)`` of mu_max for this class (``hi`` is inf for DRY)."""
        return MU_BANDS[self]


#: lower bounds of mu_max: DRY >= 0.8 > WET >= 0.5 > SNOW >= 0.25 > ICE
MU_DRY_MIN = 0.8
MU_WET_MIN = 0.5
MU_SNOW_MIN = 0.25

MU_BANDS: dict[RoadClass, tuple[float, float]] = {
    RoadClass.DRY: (MU_DRY_MIN, float("inf")),
    RoadClass.WET: (MU_WET_MIN, MU_DRY_MIN),
    RoadClass.SNOW: (MU_SNOW_MIN, MU_WET_MIN),
    RoadClass.ICE: (0.0, MU_SNOW_MIN),
}


def classify_mu(mu_max: float) -> RoadClass:
    """The road class of a peak friction coefficient."""
    if mu_max >= MU_DRY_MIN:
        return RoadClass.DRY
    if mu_max >= MU_WET_MIN:
        return RoadClass.WET
    if mu_max >= MU_SNOW_MIN:
        return RoadClass.SNOW
    return RoadClass.ICE


def classify_theta(theta: float, mu_s: float) -> RoadClass:
    """The road class of theta for a tyre with static friction ``mu_s`` (mu_max = mu_s/theta)."""
    if not theta > 0:
        raise ValueError(f"theta must be > 0, got {theta!r}")
    return classify_mu(mu_s / theta)


def theta_band(road_class: RoadClass, mu_s: float) -> tuple[float, float]:
    """``[lo, hi)`` of theta for a class (``hi`` is inf for ICE): theta = mu_s / mu_max."""
    mu_lo, mu_hi = road_class.mu_band
    lo = mu_s / mu_hi if mu_hi != float("inf") else 0.0
    hi = mu_s / mu_lo if mu_lo > 0 else float("inf")
    return lo, hi
