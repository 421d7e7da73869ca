"""Replay: the gateway core over a recorded log, on the log's own timestamps.

The same :class:`~roadest_can.gateway.core.GatewayCore` as the live daemon; time comes from the
frames instead of the clock. Ticks run on the grid ``t0 + k/rate`` anchored at the first frame;
a tick at ``T`` sees every frame stamped at or before ``T`` (as the live loop sees what arrived
before it woke). The log is streamed (memory does not grow with its length) and the output is a
function of the input only, so the same log always gives byte-identical output.

Time that makes no sense is not followed. A frame whose timestamp is not a time (NaN, infinite,
negative, beyond 2**32 s) is a rejected line, counted in the report. A gap between two frames
longer than ``max_gap_s`` (default 10 s) and a timestamp more than
:data:`STEP_BACK_TOLERANCE_S` before the newest one each end a *segment*: the segment's last tick
runs, no output is written for the gap, the core forgets the time line
(:meth:`~roadest_can.gateway.core.GatewayCore.discontinuity`) and the next segment starts on the
grid of its own first frame. So the work, and the output, is bounded by the time the log covers,
never by the values of its timestamps. The outputs are written under a temporary name and
renamed at the end: a failed or interrupted replay leaves no partial file (see
:mod:`roadest_can.outfile`).
"""

from __future__ import annotations

import csv
import itertools
import logging
import math
import sys
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from roadest_can.canlog import CandumpWriter, LogStats, iter_log
from roadest_can.errors import InputFileError, UsageError
from roadest_can.frame import Frame
from roadest_can.gateway.assembly import build_core
from roadest_can.gateway.config import GatewayConfig
from roadest_can.gateway.core import Estimate, GatewayCore
from roadest_can.gateway.vehicle_core import VehicleCore
from roadest_can.outfile import AtomicFile, check_outputs
from roadest_can.pickling import reduce_dataclass

log = logging.getLogger(__name__)

CSV_FIELDS = (
    "t_s",
    "theta",
    "theta_std",
    "mu_max",
    "v_est_m_s",
    "omega_est_rad_s",
    "friction_force_n",
    "slip",
    "innovation",
    "status",
)
#: s; a gap between frames longer than this ends a segment (no output for it, estimator restarts)
DEFAULT_MAX_GAP_S = 10.0
#: s; a frame stamped this much before the newest one starts a new segment (less: out of order)
STEP_BACK_TOLERANCE_S = 0.1
#: s; timestamps at or beyond this (year 2106) are not times
MAX_TIMESTAMP_S = 4294967296.0


@dataclass(frozen=True)
class ReplayReport:
    frames_in: int
    frames_out: int
    log_duration_s: float
    wall_s: float
    accepted: int
    rejected: dict[str, int]
    ignored: int
    final: Estimate | None
    segments: int = 1  #: runs of consistent time (split by long gaps and steps back)
    gaps: int = 0  #: gaps longer than the limit
    longest_gap_s: float = 0.0
    steps_back: int = 0  #: timestamps going back more than the tolerance
    bad_timestamps: int = 0  #: frames whose timestamp is not a time (not replayed)
    first_bad_timestamp_line: int = 0  #: line (frame, not candump text) of the first of them

    @property
    def speedup(self) -> float:
        return self.log_duration_s / self.wall_s if self.wall_s > 0 else math.inf

    def summary(self) -> str:
        rejected = ", ".join(f"{k} {v}" for k, v in self.rejected.items() if v) or "none"
        final = (
            f"final theta {self.final.theta:.3f} ({self.final.status.name})"
            if self.final
            else "no estimate"
        )
        return (
            f"{self.frames_in} frames in, {self.frames_out} out; "
            f"{self.log_duration_s:.1f} s of log in {self.wall_s:.2f} s "
            f"({self.speedup:.0f}x real time, "
            f"{self.frames_in / self.wall_s if self.wall_s else 0:.0f} frames/s); "
            f"{self.timeline()}; "
            f"accepted {self.accepted}, ignored {self.ignored}, rejected: {rejected}; {final}"
        )

    def timeline(self) -> str:
        """``1 segment`` or ``3 segments (1 gap, longest 10800.0 s; 1 step back); 2 bad
        timestamps``."""
        text = f"{self.segments} segment{'s' if self.segments != 1 else ''}"
        breaks = []
        if self.gaps:
            breaks.append(
                f"{self.gaps} gap{'s' if self.gaps != 1 else ''} without output, "
                f"longest {self.longest_gap_s:.1f} s"
            )
        if self.steps_back:
            breaks.append(f"{self.steps_back} step{'s' if self.steps_back != 1 else ''} back")
        if breaks:
            text += f" ({'; '.join(breaks)})"
        if self.bad_timestamps:
            text += (
                f", {self.bad_timestamps} frame{'s' if self.bad_timestamps != 1 else ''} "
                f"with a timestamp that is not a time skipped (first at line "
                f"{self.first_bad_timestamp_line})"
            )
        return text

    def __reduce__(self) -> tuple[Any, tuple[Any, ...]]:
        return reduce_dataclass(self)  # compiled: pickle through __init__


def replay(
    in_path: str | Path,
    out_path: str | Path,
    config: GatewayConfig,
    csv_path: str | Path | None = None,
    merge: bool = False,
    progress: Callable[[int, float], None] | None = None,
    max_gap_s: float = DEFAULT_MAX_GAP_S,
) -> ReplayReport:
    """Run the gateway core over ``in_path``; write its frames (``merge``: with the input).

    Refuses (:class:`UsageError`) an output that is the input or the other output; a log that
    cannot be read, holds no frame, or no frame on an input id is an :class:`InputFileError`.
    Either way no output file is created or changed.
    """
    check_outputs([("--out", out_path), ("--csv", csv_path)], [("log", in_path)])
    if not (max_gap_s > 0 and math.isfinite(max_gap_s)):
        raise UsageError("--max-gap", f"must be a finite number > 0, got {max_gap_s!r}")
    core = build_core(config)
    period = 1.0 / config.loop.rate_hz
    ids = None if merge else {f["can_id"] for f in core.gate.can_filters()}
    started = time.perf_counter()
    stats = LogStats()
    frames = iter_log(in_path, ids, stats)
    first = next(frames, None)  # the input is opened and read before an output exists
    if first is None:
        if stats.skipped:
            raise InputFileError(in_path, _no_input_frames(core.gate.can_filters(), stats.skipped))
        raise InputFileError(in_path, "no CAN frames in it (empty, or not a log)")
    channel = config.bus.channel
    if isinstance(first.channel, str) and first.channel:
        channel = first.channel
    out = CandumpWriter(out_path, channel)
    try:
        csv_out = AtomicFile(csv_path, newline="") if csv_path is not None else None
    except BaseException:  # e.g. a FIFO that nobody reads: no partial --out either
        out.discard()
        raise
    try:
        report = _run(
            core,
            period,
            itertools.chain((first,), frames),
            stats,
            out,
            csv_out,
            channel,
            merge,
            progress,
            max_gap_s,
            started,
        )
        if report.accepted + sum(report.rejected.values()) == 0:
            raise _nothing_to_replay(in_path, report, core.gate.can_filters())
    except BaseException:
        out.discard()
        if csv_out is not None:
            csv_out.discard()
        raise
    out.close()
    if csv_out is not None:
        csv_out.commit()
    return report


def _nothing_to_replay(
    path: str | Path, report: ReplayReport, filters: list[dict[str, int | bool]]
) -> InputFileError:
    if report.bad_timestamps and report.bad_timestamps + report.ignored == report.frames_in:
        return InputFileError(
            path,
            "timestamp is not a time (NaN, infinite, negative or beyond 2**32 s); no frame on an "
            "input id has a usable one",
            report.first_bad_timestamp_line,
        )
    return InputFileError(path, _no_input_frames(filters, report.frames_in))


def _no_input_frames(filters: list[dict[str, int | bool]], frames: int) -> str:
    wanted = ", ".join(f"{int(f['can_id']):#x}" for f in filters)
    return (
        f"none of its {frames} frames is on an input id of the config ({wanted}); a log of another "
        "vehicle needs --config with its signal map (configs/signal_maps/)"
    )


def _run(
    core: GatewayCore | VehicleCore,
    period: float,
    frames: Iterator[Frame],
    stats: LogStats,
    out: CandumpWriter,
    csv_out: AtomicFile | None,
    channel: str,
    merge: bool,
    progress: Callable[[int, float], None] | None,
    max_gap_s: float,
    started: float,
) -> ReplayReport:
    writer_csv = None
    # the vehicle core adds columns (road class, confidence, ...): looked up dynamically
    extra_fields: tuple[str, ...] = getattr(core, "csv_extra_fields", ())
    csv_extra: Callable[[], list[str]] | None = getattr(core, "csv_extra", None)
    if csv_out is not None:
        writer_csv = csv.writer(csv_out.file)
        writer_csv.writerow(CSV_FIELDS + extra_fields)
    last_written: Estimate | None = None

    def run_tick(t_s: float) -> None:
        nonlocal last_written
        for msg in core.tick(t_s):
            msg.channel = channel
            out.write(msg)
        est = core.last
        if writer_csv is not None and est is not None and est is not last_written:
            last_written = est
            row = _csv_row(est)
            if csv_extra is not None:
                row += csv_extra()
            writer_csv.writerow(row)

    # A core that can say until when its ticks do nothing (the vehicle core: samples are applied
    # at their own timestamps, whichever tick applies them) has those ticks left out: a tick is
    # run only from half a period before its next output's deadline (the core's own check
    # decides there), and where ticks were left out the core is told (close_batch) so that it
    # sorts the samples of each tick apart, as the ticks would have (frames out of order). The
    # one-wheel core predicts in every tick: all of its ticks run.
    quiet_until: Callable[[], float] | None = getattr(core, "quiet_until", None)
    close_batch: Callable[[], None] | None = getattr(core, "close_batch", None)
    quiet_margin_s = 0.5 * period
    frames_in = 0
    bad_timestamps = steps_back = gaps = segments = first_bad_line = 0
    longest_gap_s = covered_s = 0.0
    tolerance_s = STEP_BACK_TOLERANCE_S
    # frames stamped within [low, high] continue the segment; anything else is looked at closely
    low, high = math.inf, -math.inf
    t0 = t_newest = 0.0
    k = 1
    for frame in frames:
        frames_in += 1
        t = frame.timestamp
        if not low <= t <= high:  # NaN fails this too
            if not 0.0 <= t < MAX_TIMESTAMP_S:
                bad_timestamps += 1
                if not first_bad_line:
                    first_bad_line = stats.line
                continue
            if segments:  # a discontinuity: end this segment as the log's end would
                run_tick(t0 + k * period)
                covered_s += t_newest - t0
                if t > high:
                    gaps += 1
                    longest_gap_s = max(longest_gap_s, t - t_newest)
                else:
                    steps_back += 1
                core.discontinuity()
            segments += 1
            t0 = t_newest = t
            k = 1
            low, high = t - tolerance_s, t + max_gap_s
        elif t > t_newest:
            t_newest = t
            low, high = t - tolerance_s, t + max_gap_s
        if quiet_until is None or close_batch is None:
            while (tick := t0 + k * period) < t:
                run_tick(tick)
                k += 1
        else:
            quiet_s = quiet_until() - quiet_margin_s
            skipped = False
            while (tick := t0 + k * period) < t:
                if tick < quiet_s:
                    skipped = True
                else:
                    run_tick(tick)
                    skipped = False
                    quiet_s = quiet_until() - quiet_margin_s
                k += 1
            if skipped:
                close_batch()
        if merge:
            out.write(frame)
        core.on_frame(frame)
        if progress is not None and frames_in % 200_000 == 0:
            progress(frames_in, covered_s + t_newest - t0)
    if segments:
        run_tick(t0 + k * period)
        covered_s += t_newest - t0
    gate = core.gate
    return ReplayReport(
        frames_in=frames_in + stats.skipped,
        frames_out=out.count,
        log_duration_s=covered_s,
        wall_s=time.perf_counter() - started,
        accepted=gate.accepted,
        rejected={r.value: n for r, n in gate.rejections.items()},
        ignored=gate.ignored + stats.skipped,
        final=core.last,
        segments=segments,
        gaps=gaps,
        longest_gap_s=longest_gap_s,
        steps_back=steps_back,
        bad_timestamps=bad_timestamps,
        first_bad_timestamp_line=first_bad_line,
    )


def _csv_row(est: Estimate) -> list[str]:
    return [
        f"{est.t_s:.6f}",
        f"{est.theta:.6f}",
        f"{est.theta_std:.6f}",
        f"{est.mu_max:.6f}",
        f"{est.v_est_m_s:.6f}",
        f"{est.omega_est_rad_s:.6f}",
        f"{est.friction_force_n:.6f}",
        f"{est.slip:.6f}",
        f"{est.innovation:.6f}",
        est.status.name,
    ]


def stderr_progress(frames: int, log_s: float) -> None:
    print(f"\r{frames} frames, {log_s:.0f} s of log", end="", file=sys.stderr, flush=True)
