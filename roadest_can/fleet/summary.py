"""One log's estimates (the replay CSV) to the figures of its fleet-table row.

Each CSV row is one RoadEstimate (every ``road_estimate_period_s``); a row lasts until the next
one (the last, one period). Only rows whose status is ``OK`` are trusted: the road class of any
other row is ``unknown``, and theta quantiles, the lowest mu_max and low-friction events are taken
over OK rows only, so a converging or stale estimate never makes a road look slippery.

The road class of a row is the CSV's ``road_class`` column when it has one (the vehicle core's
own classification: a name such as ``WET``, or the bus code 0-3; empty = unknown); otherwise it
is derived from the row's ``mu_max`` with :class:`RoadClassThresholds`.
"""

from __future__ import annotations

import csv
import enum
import math
from array import array
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from roadest_can.protocol.status import Status
from roadest_can.vehicle.road_class import MU_DRY_MIN, MU_SNOW_MIN, MU_WET_MIN


class RoadClass(enum.Enum):
    """Road classes, in the order of the ``road_class`` bus code (0 = dry ... 3 = ice)."""

    DRY = "dry"
    WET = "wet"
    SNOW = "snow"
    ICE = "ice"
    UNKNOWN = "unknown"  #: the estimate's status is not OK, or the class could not be read


#: classes of a low-friction event
LOW_FRICTION = (RoadClass.SNOW, RoadClass.ICE)
_BY_CODE = (RoadClass.DRY, RoadClass.WET, RoadClass.SNOW, RoadClass.ICE)


@dataclass(frozen=True)
class RoadClassThresholds:
    """Lower bounds of mu_max per class: ``dry >= 0.8 > wet >= 0.5 > snow >= 0.25 > ice``, by
    default the vehicle road class's own (:mod:`roadest_can.vehicle.road_class`, which gives
    their source: typical peak friction of each surface)."""

    dry_min: float = MU_DRY_MIN
    wet_min: float = MU_WET_MIN
    snow_min: float = MU_SNOW_MIN

    def classify(self, mu_max: float) -> RoadClass:
        if not math.isfinite(mu_max):
            return RoadClass.UNKNOWN
        if mu_max >= self.dry_min:
            return RoadClass.DRY
        if mu_max >= self.wet_min:
            return RoadClass.WET
        if mu_max >= self.snow_min:
            return RoadClass.SNOW
        return RoadClass.ICE


@dataclass(frozen=True)
class SummaryConfig:
    thresholds: RoadClassThresholds = field(default_factory=RoadClassThresholds)
    min_event_s: float = 0.2  #: s, shortest low-friction stretch that counts as an event


@dataclass(frozen=True)
class LowFrictionEvent:
    start_s: float  #: s, log time of its first OK low-friction estimate
    end_s: float  #: s, log time its last one ends
    road_class: RoadClass  #: the lowest class in it
    mu_max_min: float  #: lowest mu_max in it


@dataclass(frozen=True)
class LogSummary:
    estimates: int
    seconds_by_status: dict[str, float]  #: status name -> s
    seconds_by_road_class: dict[str, float]  #: class value -> s
    road_class_source: str  #: "csv" (the road_class column) or "mu_max"
    theta_p05: float
    theta_p50: float
    theta_p95: float
    mu_max_min: float
    events: tuple[LowFrictionEvent, ...]


def _class_of_code(text: str) -> RoadClass:
    value = text.strip().lower()
    if value.isdigit():
        code = int(value)
        return _BY_CODE[code] if code < len(_BY_CODE) else RoadClass.UNKNOWN
    try:
        return RoadClass(value)
    except ValueError:
        return RoadClass.UNKNOWN


class _EventTracker:
    """Maximal runs of OK rows in a low-friction class, at least ``min_event_s`` long."""

    def __init__(self, min_event_s: float) -> None:
        self.min_event_s = min_event_s
        self.events: list[LowFrictionEvent] = []
        self._start_s: float | None = None
        self._end_s = 0.0
        self._class = RoadClass.SNOW
        self._mu_min = math.inf

    def add(self, t_s: float, duration_s: float, low: RoadClass | None, mu_max: float) -> None:
        if low is None:
            self.close()
            return
        if self._start_s is None:
            self._start_s, self._class, self._mu_min = t_s, low, mu_max
        elif LOW_FRICTION.index(low) > LOW_FRICTION.index(self._class):
            self._class = low
        self._mu_min = min(self._mu_min, mu_max)
        self._end_s = t_s + duration_s

    def close(self) -> None:
        start = self._start_s
        if start is not None and self._end_s - start >= self.min_event_s:
            self.events.append(LowFrictionEvent(start, self._end_s, self._class, self._mu_min))
        self._start_s = None


def summarise_csv(
    path: str | Path, period_s: float, config: SummaryConfig | None = None
) -> LogSummary:
    """The figures of the estimates CSV at ``path`` (``period_s``: RoadEstimate period).

    Streamed: memory holds one float per OK row (for the theta quantiles), not the rows.
    """
    config = config or SummaryConfig()
    by_status = dict.fromkeys((s.name for s in Status), 0.0)
    by_class = dict.fromkeys((c.value for c in RoadClass), 0.0)
    theta_ok = array("d")
    mu_min = math.inf
    events = _EventTracker(config.min_event_s)
    count = 0
    with Path(path).open(newline="") as file:
        reader = csv.reader(file)
        header = next(reader, [])
        col = {name: k for k, name in enumerate(header)}
        i_t, i_theta, i_mu, i_status = col["t_s"], col["theta"], col["mu_max"], col["status"]
        i_class = col.get("road_class")
        previous: tuple[float, float, str, RoadClass] | None = None

        def finish(row: tuple[float, float, str, RoadClass], duration_s: float) -> None:
            t, mu, status, road = row
            by_status[status] = by_status.get(status, 0.0) + duration_s
            by_class[road.value] += duration_s
            ok = status == Status.OK.name
            events.add(t, duration_s, road if ok and road in LOW_FRICTION else None, mu)

        for fields in reader:
            t, theta, mu = float(fields[i_t]), float(fields[i_theta]), float(fields[i_mu])
            status = fields[i_status]
            ok = status == Status.OK.name
            if i_class is not None:
                road = _class_of_code(fields[i_class])
            else:
                road = config.thresholds.classify(mu) if ok else RoadClass.UNKNOWN
            if ok:
                theta_ok.append(theta)
                mu_min = min(mu_min, mu)
            if previous is not None:
                finish(previous, t - previous[0])
            previous = (t, mu, status, road)
            count += 1
        if previous is not None:
            finish(previous, period_s)
    events.close()
    if theta_ok:
        p05, p50, p95 = (float(q) for q in np.quantile(np.asarray(theta_ok), [0.05, 0.5, 0.95]))
    else:
        p05 = p50 = p95 = mu_min = math.nan
    return LogSummary(
        estimates=count,
        seconds_by_status=by_status,
        seconds_by_road_class=by_class,
        road_class_source="csv" if i_class is not None else "mu_max",
        theta_p05=p05,
        theta_p50=p50,
        theta_p95=p95,
        mu_max_min=mu_min,
        events=tuple(events.events),
    )
