"""Reading and writing candump ``-L`` logs, fast, streaming.

``candump -L`` lines look like ``(1700000000.123456) vcan0 100#0102AABB`` (classic),
``(...) vcan0 100##1AABB`` (CAN FD, one hex flags nibble after ``##``), ``(...) vcan0 100#R``
(remote) and ``(...) vcan0 20000080#...`` (error frame: 8 hex digits with CAN_ERR_FLAG).
python-can's :class:`can.io.CanutilsLogReader` reads the same format into :class:`can.Message`
objects; this reader yields :class:`Frame` objects that carry the same attribute names (so the
protocol gate accepts either) at a fraction of the cost, and can skip uninteresting ids before
parsing their payload. Other formats (ASC, BLF, TRC, MF4 ...) go through python-can's readers.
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
from roadest_can.outfile import AtomicFile

CAN_ERR_FLAG = 0x20000000
CAN_ERR_BUSERROR = 0x00000080
CANFD_BRS = 0x01
CANFD_ESI = 0x02
#: suffixes read as candump ``-L`` text by the fast reader
CANDUMP_SUFFIXES = (".log", ".txt", ".candump")
#: characters of a bad line quoted in an error message
QUOTED_CHARS = 60


class LogLineError(ValueError):
    """A line of a candump log could not be parsed."""


class LogStats:
    """What a log reader saw besides the frames it yielded (filled in while it reads).

    ``skipped``: frames of an id not asked for, passed over before their payload was parsed
    (they are frames of the log all the same: a count of frames in a log is ``yielded +
    skipped``); ``line``: the line (candump text) or frame number (other formats) last read.
    """

    __slots__ = ("skipped", "line")

    def __init__(self) -> None:
        self.skipped = 0
        self.line = 0


def _quote(line: str) -> str:
    text = line.strip()
    return repr(text if len(text) <= QUOTED_CHARS else text[:QUOTED_CHARS] + "...")


def parse_line(line: str) -> Frame | None:
    """One ``candump -L`` line to a :class:`Frame`; ``None`` for a blank line."""
    parts = line.split()
    if not parts:
        return None
    if len(parts) not in (3, 4) or not (parts[0].startswith("(") and parts[0].endswith(")")):
        raise LogLineError(f"not a candump -L line: {_quote(line)}")
    stamp, channel, frame = parts[0], parts[1], parts[2]
    id_text, sep, data_text = frame.partition("#")
    if not sep or not id_text:
        raise LogLineError(f"no '<id>#<data>' in {_quote(line)}")
    if len(id_text) not in (3, 8):
        raise LogLineError(f"id {id_text[:QUOTED_CHARS]!r} is neither 3 nor 8 hex digits")
    try:
        timestamp = float(stamp[1:-1])
        can_id = int(id_text, 16)
        extended = len(id_text) > 3
        fd = brs = esi = False
        if data_text.startswith("#"):
            fd = True
            flags = int(data_text[1], 16)
            brs, esi = bool(flags & CANFD_BRS), bool(flags & CANFD_ESI)
            data_text = data_text[2:]
        if data_text[:1] in ("R", "r"):
            length = int(data_text[1:]) if len(data_text) > 1 else 0
            if not 0 <= length <= 64:
                raise ValueError(f"remote frame length {length} not in 0..64")
            return Frame(
                timestamp, can_id & 0x1FFFFFFF, bytes(length), extended, fd, True, False, channel
            )
        data = bytes.fromhex(data_text)
    except (ValueError, IndexError) as exc:
        raise LogLineError(f"bad field in {_quote(line)}: {exc}") from None
    if len(data) > 64:
        raise LogLineError(f"{len(data)} data bytes (at most 64) in {_quote(line)}")
    if extended and can_id & CAN_ERR_FLAG:
        return Frame(timestamp, can_id & 0x1FFFFFFF, data, True, False, False, True, channel)
    return Frame(
        timestamp, can_id & 0x1FFFFFFF, data, extended, fd, False, False, channel, brs, esi
    )


def iter_candump(
    file: TextIO,
    ids: Collection[int] | None = None,
    stats: LogStats | None = None,
    source: str = "<candump log>",
) -> Iterator[Frame]:
    """Frames of a ``candump -L`` text stream, in file order.

    With ``ids``, frames whose standard 11-bit id is not in ``ids`` are skipped before their
    payload is parsed (extended, error and FD frames are always parsed: the gate must see and count
    them); ``stats`` counts them. A malformed line raises :class:`InputFileError` naming
    ``source``, the line number and the problem.

    The common line, a classic data frame with a 3-digit id, is parsed inline (one ``split``, no
    function call per line); every other line, and any line the inline path cannot read, goes
    through :func:`parse_line`, which gives the same frame or the error.
    """
    wanted = None if ids is None else {f"{i:03X}" for i in ids if i <= 0x7FF}
    fromhex = bytes.fromhex
    counts = stats if stats is not None else LogStats()
    number = 0
    for line in file:
        number += 1
        parts = line.split()
        if len(parts) == 3:
            stamp, channel, body = parts
            if body[3:4] == "#" and body[4:5] not in ("#", "R", "r"):
                id_text = body[:3]
                if wanted is not None and id_text not in wanted:
                    counts.skipped += 1
                    continue
                if stamp[:1] == "(" and stamp[-1:] == ")" and len(body) <= 132:
                    try:
                        frame = Frame(
                            float(stamp[1:-1]), int(id_text, 16), fromhex(body[4:]),
                            False, False, False, False, channel, False, False,
                        )  # fmt: skip
                    except ValueError:
                        pass  # parse_line below names the problem
                    else:
                        counts.line = number
                        yield frame
                        continue
            elif wanted is not None and body[3:5] == "#R" and body[:3] not in wanted:
                counts.skipped += 1
                continue
        try:
            parsed = parse_line(line)
        except LogLineError as exc:
            raise InputFileError(source, str(exc), number) from None
        if parsed is not None:
            counts.line = number
            yield parsed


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


def format_line(frame: Frame | can.Message, channel: str = "vcan0") -> str:
    """One ``candump -L`` line (with its newline), as candump itself prints it."""
    chan = frame.channel if isinstance(frame.channel, str) and frame.channel else channel
    if frame.is_error_frame:
        head = f"{CAN_ERR_FLAG | CAN_ERR_BUSERROR | frame.arbitration_id:08X}"
    elif frame.is_extended_id:
        head = f"{frame.arbitration_id:08X}"
    else:
        head = f"{frame.arbitration_id:03X}"
    if frame.is_remote_frame:
        body = f"R{frame.dlc}" if frame.dlc else "R"
    elif frame.is_fd:
        flags = (CANFD_BRS if frame.bitrate_switch else 0) | (
            CANFD_ESI if frame.error_state_indicator else 0
        )
        body = f"#{flags:X}{bytes(frame.data).hex().upper()}"
    else:
        body = bytes(frame.data).hex().upper()
    return f"({frame.timestamp:.6f}) {chan} {head}#{body}\n"


class CandumpWriter:
    """Writes frames as ``candump -L`` lines (buffered; use as a context manager).

    The file appears under ``path`` only when the writer is closed after a successful run
    (:class:`~roadest_can.outfile.AtomicFile`): an exception inside the ``with`` block, or
    :meth:`discard`, leaves any previous file at ``path`` untouched and no partial one.
    """

    def __init__(self, path: str | Path, channel: str = "vcan0") -> None:
        self.path = Path(path)
        self.channel = channel
        self._out = AtomicFile(self.path, encoding="ascii", buffering=1 << 20)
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
