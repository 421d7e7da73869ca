"""The logs a fleet run replays, from command-line arguments: files, directories and globs."""

from __future__ import annotations

import glob
import os
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

from roadest_can.errors import ConfigError
from roadest_can.logformat import LOG_SUFFIXES


@dataclass(frozen=True)
class LogSource:
    """One log to replay."""

    path: Path  #: absolute path of the log
    vehicle: str  #: first directory below a directory argument (``DIR/<vehicle>/...``), else ""


def is_log_name(path: Path) -> bool:
    """A file name a directory scan takes as a log: a known suffix, optionally then ``.gz``."""
    suffixes = [s.lower() for s in path.suffixes]
    if suffixes and suffixes[-1] == ".gz":
        suffixes.pop()
    return bool(suffixes) and suffixes[-1] in LOG_SUFFIXES


def _vehicle_under(root: Path, path: Path) -> str:
    parts = path.relative_to(root).parts
    return parts[0] if len(parts) > 1 else ""


def find_logs(specs: Sequence[str], exclude: Path | None = None) -> list[LogSource]:
    """Every log named by ``specs``, each once, sorted by path; none under ``exclude`` (the
    fleet's output directory, whose estimates logs and CSVs a directory scan would find).

    A file is taken whatever its name (its format comes from its content); a directory is
    searched recursively for files with a log suffix (``.log``, ``.asc``, ``.blf``, ``.trc``,
    ``.mf4`` ..., also ``.gz``-compressed), the sub-directory holding a log being its vehicle
    (``DIR/<vehicle>/<log>``); anything else is a glob. An argument that names nothing is a
    :class:`ConfigError` (a typo must not shrink the fleet silently).
    """
    found: dict[Path, LogSource] = {}
    skip = exclude.resolve() if exclude is not None else None

    def add(path: Path, vehicle: str = "") -> None:
        try:  # a regular file by its real path (two names of one log are one log) ...
            path = path.resolve() if path.is_file() else path.parent.resolve() / path.name
        except (OSError, RuntimeError):  # ... anything else by its name: its row says why
            path = Path(os.path.abspath(path))
        if skip is None or not path.is_relative_to(skip):
            found.setdefault(path, LogSource(path, vehicle))

    for spec in specs:
        path = Path(spec)
        if path.is_dir():
            # every entry with a log's name but a directory: a symlink loop, a device or a FIFO
            # named .log is a failed row that names it, not a log silently left out
            logs = sorted(p for p in path.rglob("*") if is_log_name(p) and not p.is_dir())
            if not logs:
                raise ConfigError(spec, "logs", "directory holds no log (.log, .asc, .blf ...)")
            for log_path in logs:
                add(log_path, _vehicle_under(path, log_path))
        elif path.is_file():
            add(path)
        else:
            matches = sorted(Path(m) for m in glob.glob(spec, recursive=True))
            files = [m for m in matches if m.is_file()]
            if not files:
                raise ConfigError(spec, "logs", "no such file, directory or matching glob")
            for match in files:
                add(match)
    if not found:
        raise ConfigError(", ".join(specs), "logs", "every log named is under --out")
    return sorted(found.values(), key=lambda s: str(s.path))
