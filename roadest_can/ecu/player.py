"""Playing the virtual ECU's traffic: in real time onto a bus, or as fast as possible into a log."""

from __future__ import annotations

import logging
import threading
import time
from collections.abc import Iterable
from pathlib import Path

import can

from roadest_can.canlog import CandumpWriter

log = logging.getLogger(__name__)


def write_log(frames: Iterable[can.Message], path: str | Path, channel: str = "vcan0") -> int:
    """Write frames as a ``candump -L`` log; returns how many."""
    with CandumpWriter(path, channel) as out:
        for msg in frames:
            out.write(msg)
        return out.count


def play_realtime(
    frames: Iterable[can.Message],
    bus: can.BusABC,
    stop: threading.Event | None = None,
    clock=time.monotonic,
) -> dict[str, int]:
    """Send each frame at its timestamp relative to the first one, on absolute deadlines.

    Frames due at the same instant go out back to back; a send failure (bus down, ENOBUFS) is
    counted and logged, never fatal: the ECU keeps its schedule, as a real one does.
    """
    counts = {"sent": 0, "send_errors": 0}
    start = None
    t_first = 0.0
    for msg in frames:
        if stop is not None and stop.is_set():
            break
        if start is None:
            start, t_first = clock(), msg.timestamp
        due = start + (msg.timestamp - t_first)
        remaining = due - clock()
        if remaining > 0:
            if stop is not None:
                if stop.wait(remaining):
                    break
            else:
                time.sleep(remaining)
        msg.timestamp = time.time()
        try:
            bus.send(msg)
            counts["sent"] += 1
        except (can.CanError, OSError) as exc:
            counts["send_errors"] += 1
            if counts["send_errors"] in (1, 10, 100) or counts["send_errors"] % 1000 == 0:
                log.warning("ECU send failed (%d so far): %s", counts["send_errors"], exc)
    return counts
