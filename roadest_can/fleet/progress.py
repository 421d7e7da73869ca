"""The fleet's progress bar: logs done, hours of log done, failures, ETA; on a terminal only."""

from __future__ import annotations

import sys
from typing import Any, TextIO

from roadest_can.fleet.task import LogOutcome


class FleetProgress:
    """A tqdm bar on ``stream`` when it is a terminal (and not ``quiet``), else silent."""

    def __init__(self, total: int, stream: TextIO | None = None, quiet: bool = False) -> None:
        stream = stream if stream is not None else sys.stderr
        self.log_hours = 0.0
        self.failed = 0
        self.reused = 0
        self._bar: Any = None
        if not quiet and stream.isatty():
            from tqdm import tqdm

            self._bar = tqdm(total=total, unit="log", file=stream, dynamic_ncols=True)

    def update(self, outcome: LogOutcome) -> None:
        row = outcome.row
        if row.get("error"):
            self.failed += 1
        else:
            self.log_hours += float(row.get("duration_s") or 0.0) / 3600.0
        self.reused += outcome.reused
        if self._bar is not None:
            self._bar.set_postfix_str(
                f"{self.log_hours:.2f} h of log, {self.failed} failed, {self.reused} reused",
                refresh=False,
            )
            self._bar.update(1)

    def close(self) -> None:
        if self._bar is not None:
            self._bar.close()
