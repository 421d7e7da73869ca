"""Replay: the gateway core over a recorded log, on the log's own timestamps.

The same :class:`~roadest_can.gateway.core.GatewayCore` as the live daemon; time comes from the
frames instead of the clock. Ticks run on the grid ``t0 + k/rate`` anchored at the first frame;
a tick at ``T`` sees every frame stamped at or before ``T`` (as the live loop sees what arrived
before it woke). The log is streamed (memory does not grow with its length) and the output is a
function of the input only, so the same log always gives byte-identical output.
"""

from __future__ import annotations

import contextlib
import csv
import logging
import math
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any, TextIO

from roadest_can.canlog import CandumpWriter, iter_log
from roadest_can.gateway.assembly import build_core
from roadest_can.gateway.config import GatewayConfig
from roadest_can.gateway.core import Estimate
from roadest_can.pickling import reduce_dataclass

log = logging.getLogger(__name__)

CSV_FIELDS = ("t_s", "theta", "theta_std", "mu_max", "v_est_m_s", "omega_est_rad_s",
              "friction_force_n", "slip", "innovation", "status")  # fmt: skip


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
            f"accepted {self.accepted}, ignored {self.ignored}, rejected: {rejected}; {final}"
        )

    def __reduce__(self) -> tuple[Any, tuple[Any, ...]]:
        return reduce_dataclass(self)  # compiled: pickle through __init__


def replay(
    in_path: str | Path,
    out_path: str | Path,
    config: GatewayConfig,
    csv_path: str | Path | None = None,
    merge: bool = False,
    progress: Callable[[int, float], None] | None = None,
) -> ReplayReport:
    """Run the gateway core over ``in_path``; write its frames (``merge``: with the input)."""
    core = build_core(config)
    period = 1.0 / config.loop.rate_hz
    ids = None if merge else {f["can_id"] for f in core.gate.can_filters()}
    started = time.perf_counter()
    frames_in = 0
    t_first = t_last = None
    k = 1
    t0 = 0.0
    csv_file: TextIO | None = None
    writer_csv = None
    # the vehicle core adds columns (road class, confidence, ...): looked up dynamically
    extra_fields: tuple[str, ...] = getattr(core, "csv_extra_fields", ())
    csv_extra: Callable[[], list[str]] | None = getattr(core, "csv_extra", None)
    if csv_path is not None:
        csv_file = Path(csv_path).open("w", newline="")
        writer_csv = csv.writer(csv_file)
        writer_csv.writerow(CSV_FIELDS + extra_fields)
    last_written: Estimate | None = None
    channel = config.bus.channel
    # the CSV closes with the output when a bad log ends the replay early too
    with CandumpWriter(out_path, channel) as out, csv_file or contextlib.nullcontext():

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

        for frame in iter_log(in_path, ids):
            t = frame.timestamp
            if t_first is None:
                t_first = t0 = t
                if isinstance(frame.channel, str) and frame.channel:
                    channel = frame.channel
            while (tick := t0 + k * period) < t:
                run_tick(tick)
                k += 1
            if merge:
                out.write(frame)
            core.on_frame(frame)
            frames_in += 1
            t_last = t
            if progress is not None and frames_in % 200_000 == 0:
                progress(frames_in, t - t0)
        if t_first is not None:
            run_tick(t0 + k * period)
        frames_out = out.count
    wall = time.perf_counter() - started
    gate = core.gate
    return ReplayReport(
        frames_in=frames_in,
        frames_out=frames_out,
        log_duration_s=(t_last - t_first) if t_first is not None and t_last is not None else 0.0,
        wall_s=wall,
        accepted=gate.accepted,
        rejected={r.value: n for r, n in gate.rejections.items()},
        ignored=gate.ignored,
        final=core.last,
    )


def _csv_row(est: Estimate) -> list[str]:
    return [
        f"{est.t_s:.6f}", f"{est.theta:.6f}", f"{est.theta_std:.6f}", f"{est.mu_max:.6f}",
        f"{est.v_est_m_s:.6f}", f"{est.omega_est_rad_s:.6f}", f"{est.friction_force_n:.6f}",
        f"{est.slip:.6f}", f"{est.innovation:.6f}", est.status.name,
    ]  # fmt: skip


def stderr_progress(frames: int, log_s: float) -> None:
    print(f"\r{frames} frames, {log_s:.0f} s of log", end="", file=sys.stderr, flush=True)
