"""Playing the virtual ECU's traffic: in real time onto a bus, or as fast as possible into a log."""

from __future__ import annotations

import logging
import threading
import time
from collections.abc import Callable, Iterable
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
    clock: Callable[[], float] = time.monotonic,
    max_late_s: float = 0.005,
) -> dict[str, int]:
    """Send each frame at its timestamp relative to the first one, on absolute deadlines.

    Frames due at the same instant go out back to back. A frame more than ``max_late_s`` late
    (the player was descheduled) is skipped, not sent in a burst: a real ECU samples when it
    runs, so a burst of old samples stamped "now" would be physics no sensor produces. A send
    failure (bus down, ENOBUFS) is counted and logged, never fatal: the ECU keeps its schedule.
    """
    counts = {"sent": 0, "send_errors": 0, "late_skipped": 0}
    start = None
    t_first = 0.0
    for msg in frames:
        if stop is not None and stop.is_set():
            break
        if start is None:
            start, t_first = clock(), msg.timestamp
        due = start + (msg.timestamp - t_first)
        remaining = due - clock()
        if remaining < -max_late_s:
            counts["late_skipped"] += 1
            continue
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
