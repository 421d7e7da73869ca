"""The ``status`` signal of ``RoadEstimate``: how far the estimate can be trusted."""

from __future__ import annotations

import enum


class Status(enum.IntEnum):
    """Value table of ``RoadEstimate.status`` (same numbers as in ``dbc/roadest.dbc``).

    Ordered by severity, so the status of several independent checks is their ``max``.
    """

    OK = 0
    CONVERGING = 1
    LOW_EXCITATION = 2
    DEGRADED = 3
    SENSOR_TIMEOUT = 4
    FAULT = 5


def worst(*statuses: Status) -> Status:
    """The most severe of ``statuses`` (``Status.OK`` when none is given)."""
    return max(statuses, default=Status.OK)
