"""Loading DBC files once, strictly, with errors that name the file, the item and the problem."""

from __future__ import annotations

import functools
import os
import re
import stat
from pathlib import Path

import cantools
from cantools.database import Database, Message
from cantools.database.errors import Error as CantoolsError

from roadest_can.errors import ConfigError
from roadest_can.resources import dbc_path

#: bytes; the largest DBC read (opendbc's largest is about 1 MiB): beyond, not a DBC
MAX_DBC_BYTES = 64 * 1024 * 1024
_LINE = re.compile(r"line (\d+)")
_NAMED = re.compile(r"\b(message|signals?)\s+'?\"?(\w+)(?:'?\"?\s+and\s+'?\"?(\w+))?")
_WRAPPED = re.compile(r'^\w+: "(.*)"$', re.DOTALL)


def _item_of(text: str) -> str:
    """The DBC item a cantools error message is about (``line 12``, ``message X, signal Y``)."""
    line = _LINE.search(text)
    if line:
        return f"line {line.group(1)}"
    named = []
    for kind, first, second in _NAMED.findall(text):
        names = f"{first} and {second}" if second else first
        named.append(f"{'signals' if second else kind.rstrip('s')} {names}")
    return ", ".join(dict.fromkeys(named)) or "database"


def load_dbc(path: str | os.PathLike[str], strict: bool = True) -> Database:
    """Parse the DBC file at ``path`` with cantools (``strict`` checks overlaps and sizes).

    Raises :class:`ConfigError` naming the file, the item (line, message or signal) and the problem.
    """
    path = Path(path)
    try:
        mode = path.stat().st_mode
    except FileNotFoundError:
        raise ConfigError(path, "file", "not found") from None
    except OSError as exc:  # a symlink loop, a path too long ...
        raise ConfigError(path, "file", exc.strerror or str(exc)) from None
    if stat.S_ISDIR(mode):
        raise ConfigError(path, "file", "is a directory, not a DBC file")
    if not stat.S_ISREG(mode):  # /dev/zero would be read without end
        raise ConfigError(path, "file", "not a regular file")
    if path.stat().st_size > MAX_DBC_BYTES:
        raise ConfigError(path, "file", f"larger than {MAX_DBC_BYTES // (1024 * 1024)} MiB")
    try:
        db = cantools.database.load_file(path, database_format="dbc", strict=strict)
    except (CantoolsError, ValueError, KeyError, IndexError, UnicodeDecodeError) as exc:
        text = str(exc).strip() or type(exc).__name__
        unwrapped = _WRAPPED.match(text)  # cantools wraps the cause as 'DBC: "..."'
        text = unwrapped.group(1) if unwrapped else text
        raise ConfigError(path, _item_of(text), text) from exc
    if not isinstance(db, Database):  # pragma: no cover - a dbc file always gives a CAN database
        raise ConfigError(path, "database", "not a CAN database")
    if not db.messages:
        raise ConfigError(path, "database", "defines no messages (BO_)")
    return db


@functools.lru_cache(maxsize=8)
def _load_cached(path: str) -> Database:
    return load_dbc(path)


def roadest_db(path: str | os.PathLike[str] | None = None) -> Database:
    """The project's own ``dbc/roadest.dbc`` (or a compatible file), loaded once per process."""
    return _load_cached(str(Path(path).resolve() if path is not None else dbc_path()))


def _message(name: str, path: str | os.PathLike[str] | None) -> Message:
    db = roadest_db(path)
    try:
        return db.get_message_by_name(name)
    except KeyError:
        raise ConfigError(path or dbc_path(), f"message {name}", "not in the DBC") from None


def frame_id(name: str, path: str | os.PathLike[str] | None = None) -> int:
    """The frame id of message ``name`` of ``dbc/roadest.dbc`` (or the DBC at ``path``): the
    one place our ids come from."""
    return int(_message(name, path).frame_id)


def cycle_time_s(name: str, path: str | os.PathLike[str] | None = None) -> float:
    """s, the ``GenMsgCycleTime`` of message ``name`` of ``dbc/roadest.dbc`` (or ``path``)."""
    cycle_ms = _message(name, path).cycle_time
    if not cycle_ms or cycle_ms <= 0:
        raise ConfigError(path or dbc_path(), f"message {name}", "has no GenMsgCycleTime")
    return cycle_ms / 1000.0
