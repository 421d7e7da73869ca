"""The candump ``-L`` line parser and formatter: text lines to :class:`~roadest_can.frame.Frame`
objects and frames (or :class:`can.Message` s) back to lines.

``candump -L`` lines look like ``(1700000000.123456) vcan0 100#0102AABB`` (classic),
``(...) vcan0 100##1AABB`` (CAN FD, one hex flags nibble after ``##``), ``(...) vcan0 100#R``
(remote) and ``(...) vcan0 20000080#...`` (error frame: 8 hex digits with CAN_ERR_FLAG).
This is the per-line hot path of replay (an hour of 1 kHz log is 7.5 million lines; a car log's
outputs are two or three lines every 10 ms), compiled with the other kernels; file handling and
the other formats are :mod:`roadest_can.canlog`'s.
"""

from __future__ import annotations

from collections.abc import Collection, Iterator
from typing import Any, TextIO

from roadest_can.errors import InputFileError
from roadest_can.frame import Frame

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
                            float(stamp[1:-1]),
                            int(id_text, 16),
                            fromhex(body[4:]),
                            False,
                            False,
                            False,
                            False,
                            channel,
                            False,
                            False,
                        )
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


def format_line(frame: Frame | Any, channel: str = "vcan0") -> str:
    """One ``candump -L`` line (with its newline), as candump itself prints it, of a
    :class:`Frame` or anything with its attribute names (a :class:`can.Message`)."""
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
