"""Which kind of CAN log a file is, from its content first and its suffix second.

Fleets collect logs from many loggers under many names (``drive.dat``, ``trip.log.gz``, a BLF
file called ``.log``), so the reader is chosen from the file's first bytes: gzip is recognised by
its magic number and looked through; BLF (``LOGG``), MF4 (``MDF     ``) and SQLite by theirs;
text logs by their first non-blank line (candump ``-L``, Vector ASC, PEAK TRC, python-can CSV).
Only a file whose content says nothing known falls back to its suffix (``.log`` = candump), so a
corrupt candump log still reaches the candump reader, which names the line it cannot parse.

Every kind but candump is read by python-can's own reader class (MF4 needs python-can's ``mf4``
extra, asammdf); candump goes to the fast reader of :mod:`roadest_can.canlog`.
"""

from __future__ import annotations

import enum
import gzip
import os
import re
import select
import zlib
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any, TextIO

import can

from roadest_can.errors import ConfigError, InputFileError

#: bytes read to recognise a file (after decompression)
SNIFF_BYTES = 4096
GZIP_MAGIC = b"\x1f\x8b"

_CANDUMP_LINE = re.compile(r"^\(\d+(\.\d+)?\)\s+\S+\s+[0-9A-Fa-f]+#")


class LogKind(enum.Enum):
    """A log format python-can reads (the value is its usual suffix)."""

    CANDUMP = ".log"
    ASC = ".asc"
    BLF = ".blf"
    TRC = ".trc"
    MF4 = ".mf4"
    CSV = ".csv"
    SQLITE = ".db"

    @property
    def binary(self) -> bool:
        return self in (LogKind.BLF, LogKind.MF4, LogKind.SQLITE)


_BY_SUFFIX = {
    ".log": LogKind.CANDUMP,
    ".txt": LogKind.CANDUMP,
    ".candump": LogKind.CANDUMP,
    ".asc": LogKind.ASC,
    ".blf": LogKind.BLF,
    ".trc": LogKind.TRC,
    ".mf4": LogKind.MF4,
    ".csv": LogKind.CSV,
    ".db": LogKind.SQLITE,
}

#: known log suffixes, also after ``.gz`` (what a directory scan picks up)
LOG_SUFFIXES = frozenset(_BY_SUFFIX)


@dataclass(frozen=True)
class LogFormat:
    kind: LogKind
    gzipped: bool = False

    def __str__(self) -> str:
        name = self.kind.name.lower()
        return f"{name}+gzip" if self.gzipped else name


def _kind_from_content(head: bytes) -> LogKind | None:
    if head.startswith(b"LOGG"):
        return LogKind.BLF
    if head.startswith(b"MDF     "):
        return LogKind.MF4
    if head.startswith(b"SQLite format 3\x00"):
        return LogKind.SQLITE
    text = head.decode("latin-1")
    for line in text.splitlines():
        line = line.strip()
        if not line:
            continue
        lower = line.lower()
        if _CANDUMP_LINE.match(line):
            return LogKind.CANDUMP
        if lower.startswith(("date ", "base hex", "base dec")):
            return LogKind.ASC
        if line.startswith(";$FILEVERSION") or line.startswith(";###"):
            return LogKind.TRC
        if lower.startswith("timestamp,arbitration_id"):
            return LogKind.CSV
        return None  # the first line says what the file is, or nothing
    return None


def _suffix_without_gz(path: Path) -> str:
    suffixes = [s.lower() for s in path.suffixes]
    if suffixes and suffixes[-1] == ".gz":
        suffixes.pop()
    return suffixes[-1] if suffixes else ""


def detect(path: str | Path) -> LogFormat:
    """The format of the log at ``path``; :class:`ConfigError` when neither its content nor its
    suffix names one (or it cannot be read)."""
    path = Path(path)
    try:
        with path.open("rb") as raw:
            head = raw.read(SNIFF_BYTES)
        gzipped = head.startswith(GZIP_MAGIC)
        if gzipped:
            with gzip.open(path, "rb") as inner:
                head = inner.read(SNIFF_BYTES)
    except (OSError, EOFError, zlib.error) as exc:  # zlib: a damaged gzip stream
        raise ConfigError(path, "log", f"cannot read: {exc}") from None
    kind = _kind_from_content(head)
    if kind is None:
        kind = _BY_SUFFIX.get(_suffix_without_gz(path))
    if kind is None:
        raise ConfigError(path, "log format", "not a CAN log python-can reads (unknown content)")
    return LogFormat(kind, gzipped)


#: s a FIFO's reader waits for the first bytes from a writer before it gives up
FIFO_WAIT_S = 5.0


def open_fifo_text(path: str | Path, wait_s: float = FIFO_WAIT_S) -> TextIO:
    """A text stream of the FIFO at ``path`` (``candump -L > fifo``), once a writer has sent its
    first bytes. A plain ``open`` of a FIFO blocks until a writer opens it, for ever if none
    does; here it is opened without blocking, and :class:`InputFileError` is raised when nothing
    has arrived after ``wait_s``. A writer that ends without writing is an empty log."""
    fd = os.open(path, os.O_RDONLY | os.O_NONBLOCK)
    try:
        poller = select.poll()
        poller.register(fd, select.POLLIN)
        if not poller.poll(max(0.0, wait_s) * 1000.0):
            raise InputFileError(path, f"FIFO: no writer sent anything within {wait_s:g} s")
        os.set_blocking(fd, True)
        return os.fdopen(fd, "r", encoding="ascii", errors="replace")
    except BaseException:
        os.close(fd)
        raise


def open_text(path: str | Path, fmt: LogFormat) -> TextIO:
    """A text stream of a text log (decompressed), ASCII with undecodable bytes replaced."""
    if fmt.gzipped:
        return gzip.open(path, "rt", encoding="ascii", errors="replace")
    return Path(path).open("r", encoding="ascii", errors="replace")


#: python-can's reader class of each kind (an attribute of ``can``)
READERS: dict[LogKind, str] = {
    LogKind.CANDUMP: "CanutilsLogReader",
    LogKind.ASC: "ASCReader",
    LogKind.BLF: "BLFReader",
    LogKind.TRC: "TRCReader",
    LogKind.MF4: "MF4Reader",
    LogKind.CSV: "CSVReader",
    LogKind.SQLITE: "SqliteReader",
}


def iter_messages(path: str | Path, fmt: LogFormat) -> Iterator[can.Message]:
    """The messages of a log through python-can's reader for its kind (closed at the end)."""
    reader_class: Any = getattr(can, READERS[fmt.kind])
    source: Any
    if fmt.gzipped:
        if fmt.kind is LogKind.SQLITE:
            raise ConfigError(path, "log format", "a gzip-compressed SQLite log cannot be read")
        source = gzip.open(path, "rb") if fmt.kind.binary else open_text(path, fmt)
    else:
        source = str(path)
    try:
        reader = reader_class(source)
    except NotImplementedError as exc:  # MF4 without asammdf (python-can's mf4 extra)
        raise ConfigError(path, "log format", f"{exc} (pip install 'roadest-can[mf4]')") from None
    except ValueError as exc:
        raise ConfigError(path, "log format", str(exc)) from None
    with reader:
        yield from reader
