"""The fleet's outputs: ``fleet.parquet`` and ``fleet.csv`` (a row per log), ``fleet.md`` and
``fleet.png`` (time in each road class per vehicle; low-friction events on a time axis).

Every file is written to a temporary name and renamed into place. The table's columns are
:data:`roadest_can.fleet.task.COLUMNS`, in that order, for failed logs too (their figures empty,
``error`` set); ``events_json`` holds the low-friction events of a log as a JSON list of
``{start_s, end_s, road_class, mu_max_min}`` (log time, s).
"""

from __future__ import annotations

import datetime
import json
import os
import uuid
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path

import pandas as pd

from roadest_can.fleet.summary import LOW_FRICTION, RoadClass
from roadest_can.fleet.task import COLUMNS, INT_COLUMNS, LogOutcome

TABLE_PARQUET = "fleet.parquet"
TABLE_CSV = "fleet.csv"
SUMMARY_MD = "fleet.md"
FIGURE_PNG = "fleet.png"

#: plot colours of the road classes
CLASS_COLOURS = {
    "dry": "#8c6d31",
    "wet": "#3182bd",
    "snow": "#9ecae1",
    "ice": "#de2d26",
    "unknown": "#bdbdbd",
}


@dataclass(frozen=True)
class FleetRun:
    """What the command says about a run."""

    outcomes: Sequence[LogOutcome]
    workers: int
    wall_s: float
    scheduler: str  #: the scheduler's address

    @property
    def failed(self) -> int:
        return sum(1 for o in self.outcomes if o.row.get("error"))

    @property
    def reused(self) -> int:
        return sum(1 for o in self.outcomes if o.reused)

    @property
    def replayed(self) -> int:
        return len(self.outcomes) - self.failed - self.reused


def table(outcomes: Sequence[LogOutcome]) -> pd.DataFrame:
    frame = pd.DataFrame([o.row for o in outcomes], columns=list(COLUMNS))
    frame["start_time_utc"] = pd.to_datetime(frame["start_time_utc"], utc=True, format="ISO8601")
    for column in INT_COLUMNS:
        frame[column] = frame[column].astype("Int64")  # counts stay integers beside failed rows
    return frame


def _atomic(path: Path, write: Callable[[Path], object]) -> None:
    temp = path.with_name(f".{path.name}.tmp-{os.getpid()}-{uuid.uuid4().hex[:8]}")
    try:
        write(temp)
        os.replace(temp, path)
    finally:
        temp.unlink(missing_ok=True)


def write_outputs(out_dir: Path, run: FleetRun) -> pd.DataFrame:
    """Write the table, the summary and the figure under ``out_dir``; return the table."""
    frame = table(run.outcomes)
    _atomic(out_dir / TABLE_PARQUET, lambda p: frame.to_parquet(p, index=False))
    _atomic(out_dir / TABLE_CSV, lambda p: frame.to_csv(p, index=False))
    _atomic(out_dir / FIGURE_PNG, lambda p: plot(frame, p))
    _atomic(out_dir / SUMMARY_MD, lambda p: p.write_text(summary_markdown(frame, run)))
    return frame


def _hours(seconds: float) -> str:
    return f"{seconds / 3600.0:.3f}"


def summary_markdown(frame: pd.DataFrame, run: FleetRun) -> str:
    ok = frame[frame["error"].isna()]
    failed = frame[frame["error"].notna()]
    road_cols = [f"s_road_{c.value}" for c in RoadClass]
    lines = [
        "# Fleet replay",
        "",
        f"{len(frame)} logs: {run.replayed} replayed, {run.reused} reused (outputs current), "
        f"{len(failed)} failed; {_hours(ok['duration_s'].sum())} h of log in "
        f"{run.wall_s:.1f} s on {run.workers} worker(s) ({run.scheduler}).",
        "",
        f"Software {', '.join(sorted(frame['software_version'].dropna().unique()))}; estimator "
        f"{', '.join(sorted(frame['estimator'].dropna().astype(str).unique()))}; config digest "
        f"`{str(frame['config_digest'].iloc[0])[:16] if len(frame) else '-'}`.",
        "",
        "Road classes from the estimate's `mu_max` (dry >= 0.8 > wet >= 0.5 > snow >= 0.25 > "
        "ice), or from the estimates' `road_class` column where they have one; time with a "
        "status other than OK is `unknown`.",
        "",
        f"![time per road class and low-friction events]({FIGURE_PNG})",
        "",
        "## Hours per road class, by vehicle",
        "",
        "| vehicle | logs | " + " | ".join(c.value for c in RoadClass) + " | low-friction events |",
        "|---|---:|" + "---:|" * len(road_cols) + "---:|",
    ]
    for vehicle, group in ok.groupby(ok["vehicle"].fillna("-"), sort=True):
        cells = " | ".join(_hours(group[c].sum()) for c in road_cols)
        events = int(group["low_friction_events"].sum())
        lines.append(f"| {vehicle} | {len(group)} | {cells} | {events} |")
    lines += ["", "## Lowest mu_max (OK estimates)", ""]
    lowest = ok.dropna(subset=["mu_max_min"]).sort_values("mu_max_min").head(10)
    if len(lowest):
        lines += [
            "| log | vehicle | lowest mu_max | events | low-friction s |",
            "|---|---|---:|---:|---:|",
        ]
        for _, row in lowest.iterrows():
            lines.append(
                f"| {Path(row['source']).name} | {row['vehicle']} | {row['mu_max_min']:.3f} | "
                f"{int(row['low_friction_events'])} | {row['low_friction_s']:.1f} |"
            )
    else:
        lines.append("No log has an OK estimate.")
    lines += ["", "## Failed logs", ""]
    if len(failed):
        lines += ["| log | error |", "|---|---|"]
        for _, row in failed.iterrows():
            error = str(row["error"]).replace("|", "\\|").replace("\n", " ")
            lines.append(f"| {row['source']} | {error} |")
    else:
        lines.append("None.")
    return "\n".join(lines) + "\n"


def plot(frame: pd.DataFrame, path: Path) -> None:
    """Time in each road class per vehicle (bars); low-friction events per vehicle over time."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.dates as mdates
    import matplotlib.pyplot as plt

    ok = frame[frame["error"].isna()]
    vehicles = sorted(ok["vehicle"].fillna("-").unique())
    fig, (bars, timeline) = plt.subplots(
        2, 1, figsize=(9, 2.5 + 0.45 * max(len(vehicles), 1) * 2), constrained_layout=True
    )
    left = [0.0] * len(vehicles)
    by_vehicle = ok.groupby(ok["vehicle"].fillna("-"))
    for road in RoadClass:
        hours = [by_vehicle[f"s_road_{road.value}"].sum().get(v, 0.0) / 3600.0 for v in vehicles]
        bars.barh(vehicles, hours, left=left, color=CLASS_COLOURS[road.value], label=road.value)
        left = [a + b for a, b in zip(left, hours, strict=True)]
    bars.set_xlabel("hours of log")
    bars.set_title("Time in each road class per vehicle")
    bars.legend(loc="center left", bbox_to_anchor=(1.0, 0.5), fontsize="small")
    for k, vehicle in enumerate(vehicles):
        for _, row in ok[ok["vehicle"].fillna("-") == vehicle].iterrows():
            for event in json.loads(row["events_json"] or "[]"):
                start = datetime.datetime.fromtimestamp(event["start_s"], datetime.timezone.utc)
                end = datetime.datetime.fromtimestamp(event["end_s"], datetime.timezone.utc)
                timeline.plot(
                    [start, end],
                    [k, k],
                    linewidth=8,
                    solid_capstyle="butt",
                    color=CLASS_COLOURS[event["road_class"]],
                )
    timeline.set_yticks(range(len(vehicles)), vehicles)
    timeline.set_ylim(-0.5, max(len(vehicles), 1) - 0.5)
    locator = mdates.AutoDateLocator()
    timeline.xaxis.set_major_locator(locator)
    timeline.xaxis.set_major_formatter(mdates.ConciseDateFormatter(locator))
    timeline.set_xlabel("time (UTC)")
    names = ", ".join(c.value for c in LOW_FRICTION)
    timeline.set_title(f"Low-friction events ({names}, OK estimates)")
    fig.savefig(path, dpi=100, format="png")
    plt.close(fig)
