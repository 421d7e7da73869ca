"""The gateway's status file: what ``roadest-can health`` (the container healthcheck) reads.

The daemon rewrites a small JSON file from its loop (atomically: temporary file, then rename)::

    {"state": "running", "updated_monotonic_s": 1234.5, "updated_wall_s": 1718000000.0,
     "pid": 42, "detail": "socketcan:can0, estimate valid"}

A reader calls it healthy when the state is ``running`` and the file is fresh by ``CLOCK_MONOTONIC``
(one clock for the whole host, containers included, and immune to wall-clock steps). A file from a
previous boot carries a monotonic time in the future or far in the past, so it is never fresh.
"""

from __future__ import annotations

import enum
import errno
import json
import math
import os
import stat
import tempfile
from collections.abc import Mapping
from dataclasses import dataclass, fields
from pathlib import Path

from roadest_can.errors import InvalidInputError

STATUS_FILE_VAR = "ROADEST_CAN_STATUS_FILE"
STATUS_FILE_NAME = "status.json"
DEFAULT_STATUS_PATH = Path("/run/roadest-can") / STATUS_FILE_NAME
#: bytes; a status file is a few hundred: anything read beyond this is not one
MAX_STATUS_BYTES = 65536
#: clock difference tolerated between writer and reader before a file counts as "from the future"
FUTURE_TOLERANCE_S = 1.0


class ServiceState(str, enum.Enum):
    STARTING = "starting"
    RUNNING = "running"
    RELOADING = "reloading"
    STOPPING = "stopping"
    FAILED = "failed"


@dataclass(frozen=True)
class ServiceStatus:
    state: ServiceState
    #: CLOCK_MONOTONIC when written, s (time.monotonic() on Linux)
    updated_monotonic_s: float
    #: wall clock when written, s since the epoch (for humans reading the file)
    updated_wall_s: float
    pid: int
    #: one line for humans: bus, estimate validity, last error
    detail: str = ""


def status_path(env: Mapping[str, str] | None = None) -> Path:
    """Where the status file lives: ``$ROADEST_CAN_STATUS_FILE``, else in the runtime directory.

    The runtime directory is systemd's ``$RUNTIME_DIRECTORY`` (``RuntimeDirectory=roadest-can``,
    i.e. ``/run/roadest-can``), else ``$STATE_DIRECTORY``, else ``/run/roadest-can``.
    """
    env = os.environ if env is None else env
    explicit = env.get(STATUS_FILE_VAR)
    if explicit:
        return Path(explicit)
    for var in ("RUNTIME_DIRECTORY", "STATE_DIRECTORY"):
        value = env.get(var)
        if value:  # systemd joins several directories with ":"; the first is ours
            return Path(value.split(":")[0]) / STATUS_FILE_NAME
    return DEFAULT_STATUS_PATH


def write_status(path: Path, status: ServiceStatus) -> None:
    """Replace the status file atomically, so a reader never sees half a file.

    The daemon's loop calls this every second, so it does only what it needs: a flat record
    (no ``asdict`` deep copy), one encode and one write, and the directory is created only when
    it is missing."""
    record = {f.name: getattr(status, f.name) for f in fields(status)}  # flat: no deep copy
    record["state"] = status.state.value
    text = json.dumps(record)
    if path.exists() and not path.is_file():  # renaming onto a device would replace the node
        raise IsADirectoryError(errno.EISDIR, "not a regular file", str(path))
    try:
        fd, tmp_name = tempfile.mkstemp(prefix=f".{path.name}.", dir=path.parent)
    except FileNotFoundError:  # the directory is gone (or never was): create it, once
        path.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp_name = tempfile.mkstemp(prefix=f".{path.name}.", dir=path.parent)
    try:
        with os.fdopen(fd, "w", encoding="utf-8") as handle:
            handle.write(text)
        os.replace(tmp_name, path)
    except BaseException:
        Path(tmp_name).unlink(missing_ok=True)
        raise


def read_status(path: Path) -> ServiceStatus:
    """Parse a status file; :class:`InvalidInputError` names the file and what is wrong.

    Only a regular file is read (a FIFO would wait for a writer for ever, a directory is not
    one); the times must be finite numbers and the pid an integer (a NaN time would compare as
    neither old nor from the future, and so pass for fresh)."""
    try:
        fd = os.open(path, os.O_RDONLY | os.O_NONBLOCK)  # a FIFO must not block the check
    except FileNotFoundError:
        raise InvalidInputError(f"{path}: no status file (is the gateway running?)") from None
    except OSError as exc:
        raise InvalidInputError(f"{path}: unreadable status file: {exc.strerror}") from None
    mode = os.fstat(fd).st_mode
    if not stat.S_ISREG(mode):
        os.close(fd)
        what = "a directory" if stat.S_ISDIR(mode) else "not a regular file"
        raise InvalidInputError(f"{path}: status file is {what}")
    with os.fdopen(fd, "rb") as handle:
        try:  # at most what a status file can be
            record = json.loads(handle.read(MAX_STATUS_BYTES).decode("utf-8"))
        except (OSError, ValueError) as exc:
            raise InvalidInputError(f"{path}: unreadable status file: {exc}") from None
    if not isinstance(record, dict):
        raise InvalidInputError(f"{path}: status file is not a JSON object")
    try:
        return ServiceStatus(
            state=ServiceState(record["state"]),
            updated_monotonic_s=_finite(record["updated_monotonic_s"], "updated_monotonic_s"),
            updated_wall_s=_finite(record["updated_wall_s"], "updated_wall_s"),
            pid=_pid(record["pid"]),
            detail=str(record.get("detail", "")),
        )
    except KeyError as exc:
        raise InvalidInputError(f"{path}: status file lacks {exc.args[0]!r}") from None
    except (TypeError, ValueError) as exc:
        raise InvalidInputError(f"{path}: bad value in status file: {exc}") from None


def _finite(value: object, key: str) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise TypeError(f"{key} must be a number, got {value!r}")
    if not math.isfinite(value):
        raise ValueError(f"{key} must be finite, got {value!r}")
    return float(value)


def _pid(value: object) -> int:
    if isinstance(value, bool) or not isinstance(value, int) or value < 0:
        raise TypeError(f"pid must be an integer >= 0, got {value!r}")
    return value


def assess(status: ServiceStatus, now_monotonic_s: float, max_age_s: float) -> tuple[bool, str]:
    """(healthy, reason) for a status read at monotonic time ``now_monotonic_s``."""
    age_s = now_monotonic_s - status.updated_monotonic_s
    if age_s < -FUTURE_TOLERANCE_S:
        return False, f"status written {-age_s:.1f} s in the future (stale file from another boot)"
    if status.state is ServiceState.STOPPING:  # a clean stop writes this last: not a stuck loop
        return False, f"stopped {max(age_s, 0.0):.1f} s ago: {status.detail}".rstrip(": ")
    if status.state is not ServiceState.RUNNING:
        return False, f"state {status.state.value}: {status.detail}".rstrip(": ")
    if age_s > max_age_s:
        return False, f"status is {age_s:.1f} s old (limit {max_age_s:g} s): the loop is stuck"
    return True, f"running, updated {max(age_s, 0.0):.1f} s ago: {status.detail}".rstrip(": ")
