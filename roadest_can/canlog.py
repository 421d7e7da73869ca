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

from collections.abc import Collection, Iterator
from pathlib import Path
from typing import TextIO

import can

from roadest_can import logformat
from roadest_can.errors import ConfigError
from roadest_can.frame import Frame

CAN_ERR_FLAG = 0x20000000
CAN_ERR_BUSERROR = 0x00000080
CANFD_BRS = 0x01
CANFD_ESI = 0x02


class LogLineError(ValueError):
    """A line of a candump log could not be parsed."""


def parse_line(line: str) -> Frame | None:
    """One ``candump -L`` line to a :class:`Frame`; ``None`` for a blank line."""
    parts = line.split()
    if not parts:
        return None
    if len(parts) not in (3, 4) or not (parts[0].startswith("(") and parts[0].endswith(")")):
        raise LogLineError(f"not a candump -L line: {line.strip()!r}")
    stamp, channel, frame = parts[0], parts[1], parts[2]
    id_text, sep, data_text = frame.partition("#")
    if not sep or not id_text:
        raise LogLineError(f"no '<id>#<data>' in {line.strip()!r}")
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
            return Frame(
                timestamp, can_id & 0x1FFFFFFF, bytes(length), extended, fd, True, False, channel
            )
        data = bytes.fromhex(data_text)
    except (ValueError, IndexError) as exc:
        raise LogLineError(f"bad field in {line.strip()!r}: {exc}") from None
    if extended and can_id & CAN_ERR_FLAG:
        return Frame(timestamp, can_id & 0x1FFFFFFF, data, True, False, False, True, channel)
    return Frame(
        timestamp, can_id & 0x1FFFFFFF, data, extended, fd, False, False, channel, brs, esi
    )


def iter_candump(file: TextIO, ids: Collection[int] | None = None) -> Iterator[Frame]:
    """Frames of a ``candump -L`` text stream, in file order.

    With ``ids``, frames whose standard 11-bit id is not in ``ids`` are skipped before their
    payload is parsed (extended, error and FD frames are always parsed: the gate must see and count
    them). Malformed lines raise :class:`LogLineError` naming the line number.

    The common line, a classic data frame with a 3-digit id, is parsed inline (one ``split``, no
    function call per line); every other line, and any line the inline path cannot read, goes
    through :func:`parse_line`, which gives the same frame or the error.
    """
    wanted = None if ids is None else {f"{i:03X}" for i in ids if i <= 0x7FF}
    fromhex = bytes.fromhex
    for number, line in enumerate(file, 1):
        parts = line.split()
        if len(parts) == 3:
            stamp, channel, body = parts
            if body[3:4] == "#" and body[4:5] not in ("#", "R", "r"):
                id_text = body[:3]
                if wanted is not None and id_text not in wanted:
                    continue
                if stamp[:1] == "(" and stamp[-1:] == ")":
                    try:
                        yield Frame(
                            float(stamp[1:-1]), int(id_text, 16), fromhex(body[4:]),
                            False, False, False, False, channel, False, False,
                        )  # fmt: skip
                        continue
                    except ValueError:
                        pass  # parse_line below names the problem
            elif wanted is not None and body[3:5] == "#R" and body[:3] not in wanted:
                continue
        try:
            frame = parse_line(line)
        except LogLineError as exc:
            raise LogLineError(f"line {number}: {exc}") from None
        if frame is not None:
            yield frame


def iter_log(path: str | Path, ids: Collection[int] | None = None) -> Iterator[Frame]:
    """Frames of any log python-can reads, gzip-compressed or not, its format recognised from
    its content (:mod:`roadest_can.logformat`); candump text by the fast reader."""
    path = Path(path)
    if not path.exists():
        raise ConfigError(path, "log", "file not found")
    fmt = logformat.detect(path)
    if fmt.kind is logformat.LogKind.CANDUMP:
        with logformat.open_text(path, fmt) as file:
            yield from iter_candump(file, ids)
        return
    for msg in logformat.iter_messages(path, fmt):
        yield Frame.from_message(msg)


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
    """Writes frames as ``candump -L`` lines (buffered; use as a context manager)."""

    def __init__(self, path: str | Path, channel: str = "vcan0") -> None:
        self.path = Path(path)
        self.channel = channel
        self._file = self.path.open("w", encoding="ascii", buffering=1 << 20)
        self.count = 0

    def write(self, frame: Frame | can.Message) -> None:
        self._file.write(format_line(frame, self.channel))
        self.count += 1

    def close(self) -> None:
        self._file.close()

    def __enter__(self) -> CandumpWriter:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
