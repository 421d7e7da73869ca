"""Reading and writing candump ``-L`` logs, fast, streaming.

``candump -L`` lines look like ``(1700000000.123456) vcan0 100#0102AABB`` (classic),
``(...) vcan0 100##1AABB`` (CAN FD, one hex flags nibble after ``##``), ``(...) vcan0 100#R``
(remote) and ``(...) vcan0 20000080#...`` (error frame: 8 hex digits with CAN_ERR_FLAG).
python-can's :class:`can.io.CanutilsLogReader` reads the same format into :class:`can.Message`
objects; this reader yields :class:`Frame` objects that carry the same attribute names (so the
protocol gate accepts either) at a fraction of the cost, and can skip uninteresting ids before
parsing their payload (the line parser is the kernel :mod:`roadest_can.kernels.candump`). Other
formats (ASC, BLF, TRC, MF4 ...) go through python-can's readers.
"""

from __future__ import annotations

import gzip
import stat
import zlib
from collections.abc import Collection, Iterator
from pathlib import Path
from typing import IO, Any, TextIO

import can
from can.io.generic import BinaryIOMessageReader, TextIOMessageReader

from roadest_can import logformat
from roadest_can.errors import ConfigError, InputFileError
from roadest_can.frame import Frame
from roadest_can.kernels.candump import (
    CANDUMP_SUFFIXES,
    QUOTED_CHARS,
    LogLineError,
    LogStats,
    format_line,
    iter_candump,
    parse_line,
)
from roadest_can.outfile import AtomicFile

__all__ = [
    "CANDUMP_SUFFIXES",
    "CandumpWriter",
    "LogLineError",
    "LogStats",
    "format_line",
    "iter_candump",
    "iter_log",
    "parse_line",
]


def _check_log_file(path: Path) -> None:
    try:
        info = path.stat()
    except FileNotFoundError:
        raise InputFileError(path, "file not found") from None
    except OSError as exc:
        raise InputFileError(path, exc.strerror or str(exc)) from None
    if stat.S_ISDIR(info.st_mode):
        raise InputFileError(path, "is a directory, not a log file")
    if not (stat.S_ISREG(info.st_mode) or stat.S_ISFIFO(info.st_mode)):
        raise InputFileError(path, "not a regular file")


def iter_log(
    path: str | Path, ids: Collection[int] | None = None, stats: LogStats | None = None
) -> Iterator[Frame]:
    """Frames of any log python-can reads; candump text (``.log``) by the fast reader.

    Every problem with the file is an :class:`InputFileError` naming it (and the line or frame
    where known): missing, not a file, a format python-can does not know, or content its reader
    cannot parse. python-can's readers raise whatever their parsers raise on damaged input
    (``struct.error``, ``UnicodeDecodeError``, ``zlib.error``, ...); all of it is turned into
    that one error here.
    """
    path = Path(path)
    _check_log_file(path)
    counts = stats if stats is not None else LogStats()
    log_format = _detect(path)
    if log_format.kind is logformat.LogKind.CANDUMP:
        try:
            with _open_candump(path, log_format) as file:
                yield from iter_candump(file, ids, counts, str(path))
        except (OSError, EOFError, zlib.error) as exc:  # a truncated or damaged gzip stream too
            raise InputFileError(path, _describe(exc), counts.line or None) from None
        return
    yield from _iter_python_can(path, log_format, counts)


def _open_candump(path: Path, log_format: logformat.LogFormat) -> TextIO:
    if stat.S_ISFIFO(path.stat().st_mode):
        return logformat.open_fifo_text(path)
    return logformat.open_text(path, log_format)


def _detect(path: Path) -> logformat.LogFormat:
    """The log's format from its content (:mod:`roadest_can.logformat`); a FIFO cannot be looked
    into and read again, so it is candump text, the format of ``candump -L`` piped in."""
    if stat.S_ISFIFO(path.stat().st_mode):
        return logformat.LogFormat(logformat.LogKind.CANDUMP)
    try:
        return logformat.detect(path)
    except ConfigError as exc:
        raise InputFileError(path, exc.problem) from None


def _iter_python_can(
    path: Path, log_format: logformat.LogFormat, counts: LogStats
) -> Iterator[Frame]:
    fmt = str(log_format)
    handles: list[IO[Any]] = []  # files opened here: closed here, whatever the reader did
    try:
        reader = _open_reader(path, log_format, handles)
    except InputFileError:
        _close(handles)
        raise
    except Exception as exc:  # a third-party parser on untrusted input: anything can come out
        _close(handles)
        raise InputFileError(path, f"unreadable {fmt} file: {_describe(exc)}") from None
    try:
        for msg in reader:
            counts.line += 1
            frame = _checked_frame(msg)
            if frame is None:
                raise InputFileError(path, f"frame {counts.line}: not a valid CAN frame")
            yield frame
    except InputFileError:
        raise
    except Exception as exc:  # as above
        where = f"frame {counts.line + 1}: " if counts.line else ""
        raise InputFileError(path, f"{where}unreadable {fmt} data: {_describe(exc)}") from None
    finally:
        try:
            reader.stop()
        except Exception:  # closing a damaged file must not hide what was wrong with it
            pass
        _close(handles)


def _open_reader(path: Path, log_format: logformat.LogFormat, handles: list[IO[Any]]) -> Any:
    """python-can's reader for the log's format (gzip decompressed), on a file opened here and
    appended to ``handles``: a reader failing in its constructor leaves it to close."""
    reader_type: Any = getattr(can, logformat.READERS[log_format.kind])
    compressed = log_format.gzipped
    text = issubclass(reader_type, TextIOMessageReader)
    if not (text or issubclass(reader_type, BinaryIOMessageReader)):
        if compressed:
            raise InputFileError(path, f"a compressed {log_format.kind.name} log cannot be read")
        return reader_type(file=path)  # a database: the reader opens it by name
    handle: Any
    if compressed:
        handle = gzip.open(path, "rt" if text else "rb", encoding="utf-8" if text else None)
    else:
        handle = path.open("r", encoding="utf-8") if text else path.open("rb")
    handles.append(handle)
    try:
        return reader_type(file=handle)
    except NotImplementedError as exc:  # MF4 without asammdf (python-can's mf4 extra)
        raise InputFileError(path, f"{exc} (pip install 'roadest-can[mf4]')") from None


def _close(handles: list[IO[Any]]) -> None:
    for handle in handles:
        try:
            handle.close()
        except Exception:  # a damaged compressed stream can fail again on close
            pass


def _checked_frame(msg: Any) -> Frame | None:
    """The frame of a python-can message, or None when its fields are not a CAN frame."""
    try:
        frame = Frame.from_message(msg)
    except (TypeError, ValueError, OverflowError):
        return None
    if not (0 <= frame.arbitration_id <= 0x1FFFFFFF and len(frame.data) <= 64):
        return None
    return frame


def _describe(exc: BaseException) -> str:
    text = " ".join(str(exc).split())
    if len(text) > 2 * QUOTED_CHARS:
        text = text[: 2 * QUOTED_CHARS] + "..."
    return f"{type(exc).__name__}: {text}" if text else type(exc).__name__


class CandumpWriter:
    """Writes frames as ``candump -L`` lines (buffered; use as a context manager).

    The file appears under ``path`` only when the writer is closed after a successful run
    (:class:`~roadest_can.outfile.AtomicFile`): an exception inside the ``with`` block, or
    :meth:`discard`, leaves any previous file at ``path`` untouched and no partial one.
    """

    def __init__(self, path: str | Path, channel: str = "vcan0") -> None:
        self.path = Path(path)
        self.channel = channel
        # UTF-8, as the reader reads: a channel name from a log may be any non-blank text
        # (Linux allows non-ASCII interface names); every other character is ASCII
        self._out = AtomicFile(self.path, encoding="utf-8", buffering=1 << 20)
        self._file = self._out.file
        self.count = 0

    def write(self, frame: Frame | can.Message) -> None:
        self._file.write(format_line(frame, self.channel))
        self.count += 1

    def close(self) -> None:
        """Finish: the file moves to ``path``."""
        self._out.commit()

    def discard(self) -> None:
        """Abandon: the partial file is removed; ``path`` stays as it was."""
        self._out.discard()

    def __enter__(self) -> CandumpWriter:
        return self

    def __exit__(self, exc_type: Any, exc: Any, tb: Any) -> None:
        if exc_type is None:
            self.close()
        else:
            self.discard()
