"""The work of one log, as it runs on a worker: replay it, summarise it, never raise.

Outputs go to ``DIR/logs/<name>-<hash of its path>/``: ``estimates.log`` and ``estimates.csv``
(exactly what ``roadest-can replay LOG --out estimates.log --csv estimates.csv`` writes, since it
is the same :func:`~roadest_can.replay.replay` call) and ``result.json`` (the row and the digests
the outputs were made from). Each is written to a temporary file and renamed into place, and
``result.json`` last, so an interrupted task (a killed worker) leaves either the previous
complete set or no ``result.json`` that matches: a rerun reuses a log's outputs only when
``result.json`` names the same input digest, config digest and software version and the outputs'
own digests still match; anything else is redone.

A log that cannot be replayed (missing, unreadable, corrupt, truncated, an unknown format) gives
a row with its ``error`` and no outputs: the task is the fleet's isolation boundary, so it
catches every exception of the replay.
"""

from __future__ import annotations

import contextlib
import dataclasses
import datetime
import hashlib
import json
import logging
import math
import os
import time
import uuid
from collections.abc import Generator, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, cast

from roadest_can import __version__
from roadest_can.canlog import iter_log
from roadest_can.errors import RoadestError
from roadest_can.fleet.digest import file_digest
from roadest_can.fleet.sources import LogSource
from roadest_can.fleet.summary import (
    LogSummary,
    LowFrictionEvent,
    RoadClass,
    SummaryConfig,
    summarise_csv,
)
from roadest_can.frame import Frame
from roadest_can.gateway.config import GatewayConfig
from roadest_can.gateway.inputs import resolve_signal_map
from roadest_can.logformat import detect
from roadest_can.protocol.gate import RejectReason
from roadest_can.protocol.signal_map import VehicleSignalMap
from roadest_can.protocol.status import Status
from roadest_can.replay import ReplayReport, replay

log = logging.getLogger(__name__)

ESTIMATES_LOG = "estimates.log"
ESTIMATES_CSV = "estimates.csv"
RESULT_JSON = "result.json"
OUTPUTS = (ESTIMATES_LOG, ESTIMATES_CSV)
TEMP_MARK = ".tmp-"

#: the columns of a row, in table order (a failed log fills the first group and ``error``)
ID_COLUMNS = (
    "source",
    "log_format",
    "vehicle",
    "input_digest",
    "config_digest",
    "estimator",
    "software_version",
)
FIGURE_COLUMNS = (
    (
        "channel",
        "start_time_s",
        "start_time_utc",
        "duration_s",
        "frames_in",
        "frames_out",
        "estimates",
        "accepted",
        "ignored",
        "rejected_total",
    )
    + tuple(f"rejected_{r.value}" for r in RejectReason)
    + tuple(f"s_status_{s.name.lower()}" for s in Status)
    + tuple(f"s_road_{c.value}" for c in RoadClass)
    + (
        "road_class_source",
        "theta_p05",
        "theta_p50",
        "theta_p95",
        "mu_max_min",
        "low_friction_events",
        "low_friction_s",
        "events_json",
        "estimates_log",
        "estimates_csv",
        "replay_wall_s",
    )
)
COLUMNS = ID_COLUMNS + FIGURE_COLUMNS + ("error",)
#: integer columns (counts)
INT_COLUMNS = (
    "frames_in",
    "frames_out",
    "estimates",
    "accepted",
    "ignored",
    "rejected_total",
    "low_friction_events",
) + tuple(f"rejected_{r.value}" for r in RejectReason)


@dataclass(frozen=True)
class LogJob:
    """Everything a worker needs for one log (pickled to it)."""

    source: LogSource
    out_root: Path  #: the fleet's ``--out`` directory
    config: GatewayConfig
    config_digest: str
    summary: SummaryConfig = field(default_factory=SummaryConfig)

    @property
    def out_dir(self) -> Path:
        return self.out_root / "logs" / output_name(self.source.path)


@dataclass(frozen=True)
class LogOutcome:
    row: dict[str, Any]
    reused: bool  #: outputs were complete and current: not replayed again


def output_name(path: Path) -> str:
    """``<file name>-<10 hex of its absolute path>``: readable, and unique in a fleet."""
    tag = hashlib.sha256(str(path).encode()).hexdigest()[:10]
    return f"{path.name}-{tag}"


def estimator_name(config: GatewayConfig) -> str | None:
    """The estimator a replay with ``config`` runs: ``vehicle`` for a vehicle signal map (the
    vehicle core's), else ``estimator.kind``."""
    try:
        if isinstance(resolve_signal_map(config.inputs, config.source), VehicleSignalMap):
            return "vehicle"
    except RoadestError:
        pass  # the replay reports it
    return config.estimator.kind.value


def base_row(job: LogJob, error: str | None = None) -> dict[str, Any]:
    """A row with the job's identity only (and ``error``): every column present."""
    row: dict[str, Any] = dict.fromkeys(COLUMNS)
    row.update(
        source=str(job.source.path),
        vehicle=job.source.vehicle or None,
        config_digest=job.config_digest,
        estimator=estimator_name(job.config),
        software_version=__version__,
        error=error,
    )
    return row


def run_job(job: LogJob) -> LogOutcome:
    """Replay one log (or reuse its current outputs); a failure is the row's ``error``."""
    row = base_row(job)
    try:
        row["log_format"] = str(detect(job.source.path))
        row["input_digest"] = file_digest(job.source.path)
        reused = _current_row(job, row["input_digest"])
        if reused is not None:
            return LogOutcome(reused, reused=True)
        row.update(_replay(job, row))
    except Exception as exc:  # the isolation boundary: any failure of one log is its row
        log.info("%s: %s", job.source.path, exc)
        row["error"] = f"{type(exc).__name__}: {exc}"
        _remove_outputs(job.out_dir)
    return LogOutcome(row, reused=False)


def _replay(job: LogJob, row: dict[str, Any]) -> dict[str, Any]:
    out_dir = job.out_dir
    out_dir.mkdir(parents=True, exist_ok=True)
    _remove_temporaries(out_dir)
    tag = f"{TEMP_MARK}{os.getpid()}-{uuid.uuid4().hex[:8]}"
    temp = {name: out_dir / f".{name}{tag}" for name in OUTPUTS}
    try:
        started = time.perf_counter()
        report = replay(
            job.source.path, temp[ESTIMATES_LOG], job.config, csv_path=temp[ESTIMATES_CSV]
        )
        wall_s = time.perf_counter() - started
        summary = summarise_csv(
            temp[ESTIMATES_CSV], job.config.outputs.road_estimate_period_s, job.summary
        )
        figures = _figures(job, report, summary, wall_s)
        done = dict(row, **figures)
        digests = {name: file_digest(path) for name, path in temp.items()}
        (out_dir / RESULT_JSON).unlink(missing_ok=True)
        for name, path in temp.items():
            os.replace(path, out_dir / name)
        result = {
            "input_digest": row["input_digest"],
            "config_digest": job.config_digest,
            "software_version": __version__,
            "outputs": digests,
            "row": done,
        }
        _write_atomic(out_dir / RESULT_JSON, json.dumps(result, indent=1, sort_keys=True))
        return figures
    finally:
        for path in temp.values():
            path.unlink(missing_ok=True)


def _figures(
    job: LogJob, report: ReplayReport, summary: LogSummary, wall_s: float
) -> dict[str, Any]:
    frames = cast("Generator[Frame, None, None]", iter_log(job.source.path))
    try:
        first = next(frames, None)
    finally:
        frames.close()  # a dropped generator compiled by mypyc would leave its file open
    channel = first.channel if first is not None and isinstance(first.channel, str) else ""
    start_s = first.timestamp if first is not None else math.nan
    start_utc = (
        datetime.datetime.fromtimestamp(start_s, datetime.timezone.utc).isoformat()
        if math.isfinite(start_s)
        else None
    )
    rel = job.out_dir.relative_to(job.out_root)
    figures: dict[str, Any] = {
        "vehicle": job.source.vehicle or channel or None,
        "channel": channel or None,
        "start_time_s": start_s,
        "start_time_utc": start_utc,
        "duration_s": report.log_duration_s,
        "frames_in": report.frames_in,
        "frames_out": report.frames_out,
        "estimates": summary.estimates,
        "accepted": report.accepted,
        "ignored": report.ignored,
        "rejected_total": sum(report.rejected.values()),
        "road_class_source": summary.road_class_source,
        "theta_p05": summary.theta_p05,
        "theta_p50": summary.theta_p50,
        "theta_p95": summary.theta_p95,
        "mu_max_min": summary.mu_max_min,
        "low_friction_events": len(summary.events),
        "low_friction_s": sum(e.end_s - e.start_s for e in summary.events),
        "events_json": events_json(summary.events),
        "estimates_log": str(rel / ESTIMATES_LOG),
        "estimates_csv": str(rel / ESTIMATES_CSV),
        "replay_wall_s": wall_s,
    }
    for reason in RejectReason:
        figures[f"rejected_{reason.value}"] = report.rejected.get(reason.value, 0)
    for status in Status:
        figures[f"s_status_{status.name.lower()}"] = summary.seconds_by_status.get(status.name, 0.0)
    for road in RoadClass:
        figures[f"s_road_{road.value}"] = summary.seconds_by_road_class.get(road.value, 0.0)
    return figures


def events_json(events: Sequence[LowFrictionEvent]) -> str:
    """The events of a log as the table's ``events_json`` text."""
    return json.dumps([dataclasses.asdict(e) | {"road_class": e.road_class.value} for e in events])


def _current_row(job: LogJob, input_digest: str) -> dict[str, Any] | None:
    """The stored row when the outputs are complete and made from this input and config."""
    try:
        result = json.loads((job.out_dir / RESULT_JSON).read_text())
        if (
            result["input_digest"] != input_digest
            or result["config_digest"] != job.config_digest
            or result["software_version"] != __version__
        ):
            return None
        for name in OUTPUTS:
            if file_digest(job.out_dir / name) != result["outputs"][name]:
                return None
        row: dict[str, Any] = dict.fromkeys(COLUMNS)
        row.update(result["row"])
        return row
    except (OSError, ValueError, KeyError, TypeError):
        return None  # missing, partial or foreign: redo


def _write_atomic(path: Path, text: str) -> None:
    temp = path.with_name(f".{path.name}{TEMP_MARK}{os.getpid()}-{uuid.uuid4().hex[:8]}")
    try:
        temp.write_text(text)
        os.replace(temp, path)
    finally:
        temp.unlink(missing_ok=True)


def _remove_temporaries(out_dir: Path) -> None:
    """Leftovers of an attempt whose worker died (one task per log: none is running now)."""
    for path in out_dir.glob(f".*{TEMP_MARK}*"):
        with contextlib.suppress(OSError):
            path.unlink()


def _remove_outputs(out_dir: Path) -> None:
    """A log that failed now has no outputs (older ones would not be of this input)."""
    for name in (RESULT_JSON, *OUTPUTS):
        with contextlib.suppress(OSError):
            (out_dir / name).unlink()
    with contextlib.suppress(OSError):
        out_dir.rmdir()  # only when empty
