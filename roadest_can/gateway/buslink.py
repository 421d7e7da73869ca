"""The gateway's connection to its CAN bus: frames in and out, reconnects; the loop never blocks.

Two ways to receive (``bus.receive``):

* ``loop`` (the default): the estimator loop reads the bus itself once per tick, without waiting
  (``recv(timeout=0)`` until the bus has nothing more, at most ``receive_queue`` frames a tick),
  so frames wait between ticks in the kernel's socket buffer and nothing wakes up per frame. A
  background thread only opens the bus and reopens it after a failure.
* ``thread``: a background thread reads every frame as it arrives into a bounded queue (overflow
  is counted, the oldest frames are kept) that the loop drains each tick: for loops slow enough
  that a socket buffer could not hold a tick's frames.

A non-blocking read ends at the first frame python-can filters out in software, so in ``loop``
mode the gate's id filters go to the bus only where they are applied below Python (SocketCAN's
kernel filters); elsewhere the gate ignores (and counts) the ids it does not know. Sending never
waits. When the bus goes away (interface down, bus-off, ENOBUFS, the adapter unplugged) the
failure is counted and logged, and the bus is reopened with exponential backoff until it returns.
The link's waits (the backoff, the open thread's poll) and the times of its log records go
through a :class:`LinkClock` (the system's by default), so tests run the backoff on a fake one.
"""

from __future__ import annotations

import errno
import logging
import threading
import time
from collections import deque
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any, Protocol

import can

from roadest_can.gateway.config import BusConfig, ReceiveMode
from roadest_can.protocol.ratelimit import RateLimitedLog
from roadest_can.protocol.socket_queue import (
    BYTES_PER_FRAME,
    enlarge_receive_queue,
    kernel_drops,
)

log = logging.getLogger(__name__)

#: python-can interfaces whose id filters are applied below Python (SocketCAN: in the kernel)
KERNEL_FILTERED_INTERFACES = frozenset({"socketcan"})
#: errors of a send that mean the interface is down or gone, not just busy (ENOBUFS)
LINK_GONE_ERRNOS = frozenset({errno.ENETDOWN, errno.ENODEV, errno.ENXIO})


def _error_number(exc: Exception) -> int | None:
    """The errno behind a python-can error (``error_code``) or an ``OSError``."""
    if isinstance(exc, can.CanError):
        return exc.error_code
    if isinstance(exc, OSError):
        return exc.errno
    return None


class LinkClock(Protocol):
    """Where the link's time comes from: the system's monotonic clock, or a test's."""

    def monotonic_s(self) -> float:
        """s, a monotonic time (for the rate limit of log records)."""
        ...

    def wait(self, event: threading.Event, timeout_s: float) -> bool:
        """Wait up to ``timeout_s`` for ``event``; True if it was set."""
        ...


class SystemClock:
    """:class:`LinkClock` of the system: ``time.monotonic`` and ``Event.wait``."""

    def monotonic_s(self) -> float:
        return time.monotonic()

    def wait(self, event: threading.Event, timeout_s: float) -> bool:
        return event.wait(timeout_s)


@dataclass
class BusCounters:
    received: int = 0
    overflow: int = 0  #: frames dropped because the receive queue was full (``thread`` mode)
    #: frames the kernel dropped on the sockets closed so far (queue full; SocketCAN only)
    kernel_dropped_closed: int = 0
    sent: int = 0
    send_errors: int = 0
    receive_errors: int = 0
    opens: int = 0
    open_failures: int = 0


class BusLink:
    """``can.Bus`` built from config; read by the loop (``drain``) or by a thread into a queue."""

    def __init__(
        self,
        config: BusConfig,
        can_filters: Sequence[dict[str, Any]] | None,
        open_bus: Callable[[], can.BusABC] | None = None,
        clock: LinkClock | None = None,
    ) -> None:
        """``open_bus`` replaces :meth:`open_bus` (the ``can.Bus`` of ``config``), e.g. with a
        wrapper that fails on demand in tests; ``clock`` replaces the system's clock."""
        self.config = config
        self._clock: LinkClock = clock or SystemClock()
        self.can_filters = list(can_filters) if can_filters is not None else None
        self._open_bus = open_bus or self.open_bus
        self._read_in_loop = config.receive is ReceiveMode.LOOP
        self.counters = BusCounters()
        self._queue: deque[can.Message] = deque()
        self._lock = threading.Lock()
        self._stop = threading.Event()
        self._failed = threading.Event()  #: the loop's read failed: the thread reopens the bus
        self._bus: can.BusABC | None = None
        self._opened = threading.Event()
        self._healthy = False
        self._backoff_s = config.reconnect_initial_s
        #: the link's thread (it opens the bus, and in ``thread`` mode reads it), once started
        self.thread: threading.Thread | None = None
        self._warn = RateLimitedLog(log, 5.0)
        #: bytes of kernel receive queue of the open socket (SocketCAN), as the kernel set it
        self.receive_queue_bytes: int | None = None

    # -- lifecycle -------------------------------------------------------------------------------
    def start(self) -> None:
        name = "can-open" if self._read_in_loop else "can-rx"
        self.thread = threading.Thread(target=self._run, name=name, daemon=True)
        self.thread.start()

    def wait_open(self, timeout_s: float) -> bool:
        """True once the bus has been opened at least once."""
        return self._opened.wait(timeout_s)

    def stop(self, timeout_s: float = 2.0) -> None:
        self._stop.set()
        self._failed.set()  # wakes the thread at once
        if self.thread is not None:
            self.thread.join(timeout_s)
        self._close()

    @property
    def healthy(self) -> bool:
        """The bus is open and its last receive and send worked (``loop`` mode: and one of
        them has, since it was opened)."""
        return self._healthy and self._bus is not None

    def kernel_dropped(self) -> int | None:
        """Frames the kernel dropped before they were read (its socket queue was full), over
        every socket this link opened; None where the interface has no such count."""
        now = kernel_drops(self._bus)
        if now is None and not self.counters.kernel_dropped_closed:
            return None
        return self.counters.kernel_dropped_closed + (now or 0)

    # -- data ------------------------------------------------------------------------------------
    def drain(self) -> list[can.Message]:
        """The frames received since the last call, oldest first (read now in ``loop`` mode)."""
        if self._read_in_loop:
            return self._read_waiting()
        with self._lock:
            frames = list(self._queue)
            self._queue.clear()
        return frames

    def send(self, msg: can.Message) -> bool:
        """Send without waiting; False (counted, logged rate-limited) when the bus refuses it."""
        bus = self._bus
        if bus is None:
            self.counters.send_errors += 1
            return False
        try:
            bus.send(msg, timeout=self.config.send_timeout_s)
        except (can.CanError, OSError) as exc:
            self.counters.send_errors += 1
            self._healthy = False
            # The kernel reports a link going down once, to whichever call comes first; in
            # ``loop`` mode that may be this send, and then no receive would ever fail.
            gone = self._read_in_loop and _error_number(exc) in LINK_GONE_ERRNOS
            self._warn.warning(
                "send",
                self._clock.monotonic_s(),
                "CAN send failed (%s): %s%s",
                type(exc).__name__,
                exc,
                "; reopening the bus" if gone else "",
            )
            if gone:
                self._reopen_later()
            return False
        self.counters.sent += 1
        self._healthy = True
        return True

    def _read_waiting(self) -> list[can.Message]:
        """``loop`` mode: what the bus holds now, without waiting, at most ``receive_queue``
        frames (the rest stay queued in the bus for the next tick)."""
        bus = self._bus
        frames: list[can.Message] = []
        if bus is None:
            return frames
        try:
            for _ in range(self.config.receive_queue):
                msg = bus.recv(timeout=0)
                if msg is None:
                    break
                frames.append(msg)
        except (can.CanError, OSError, ValueError) as exc:
            self._receive_failed(exc)
            self._reopen_later()
        else:
            if frames:  # as in ``thread`` mode: a received frame says the bus works
                self._healthy = True
                self._backoff_s = self.config.reconnect_initial_s
        self.counters.received += len(frames)
        return frames

    # -- thread ----------------------------------------------------------------------------------
    def open_bus(self) -> can.BusABC:
        """The ``can.Bus`` of the config, with the gate's filters where they apply."""
        kwargs: dict[str, Any] = {
            "interface": self.config.interface,
            "channel": self.config.channel,
            "fd": self.config.fd,
            "receive_own_messages": False,
        }
        if self.config.bitrate is not None:
            kwargs["bitrate"] = self.config.bitrate
        if self.can_filters is not None and (
            not self._read_in_loop or self.config.interface in KERNEL_FILTERED_INTERFACES
        ):
            kwargs["can_filters"] = self.can_filters
        bus = can.Bus(**kwargs)
        # frames wait in the kernel between ticks: a queue of ``receive_queue`` frames, not the
        # default few hundred that a loop descheduled for a second overflows
        self.receive_queue_bytes = enlarge_receive_queue(bus, self.config.receive_queue)
        return bus

    def _close(self) -> None:
        bus, self._bus = self._bus, None
        self._healthy = False
        if bus is not None:
            self.counters.kernel_dropped_closed += kernel_drops(bus) or 0
            try:
                bus.shutdown()
            except (can.CanError, OSError) as exc:  # already gone
                log.debug("closing bus: %s", exc)

    def _reopen_later(self) -> None:
        """``loop`` mode: close the bus here, in the loop thread that uses it; the link's thread
        reopens it after the backoff."""
        self._close()
        self._failed.set()

    def _receive_failed(self, exc: Exception) -> None:
        self.counters.receive_errors += 1
        self._warn.warning(
            "recv", self._clock.monotonic_s(), "CAN receive failed (%s), reopening the bus", exc
        )

    def _back_off(self) -> None:
        self._clock.wait(self._stop, self._backoff_s)
        self._backoff_s = min(self._backoff_s * 2, self.config.reconnect_max_s)

    def _open(self) -> bool:
        try:
            self._bus = self._open_bus()
        except (can.CanError, OSError, ValueError) as exc:
            self.counters.open_failures += 1
            self._warn.warning(
                "open",
                self._clock.monotonic_s(),
                "cannot open CAN bus %s:%s (%s), retrying in %.1f s",
                self.config.interface,
                self.config.channel,
                exc,
                self._backoff_s,
            )
            self._back_off()
            return False
        self.counters.opens += 1
        # ``loop`` mode reopens while the link may still be down: healthy again only once a
        # frame comes in or a send goes out, so the status does not flap up at each retry
        self._healthy = not self._read_in_loop
        self._opened.set()
        queue = self.receive_queue_bytes
        log.info(
            "CAN bus %s:%s open%s",
            self.config.interface,
            self.config.channel,
            "" if queue is None else f", kernel receive queue {queue} bytes",
        )
        if queue is not None and queue < self.config.receive_queue * BYTES_PER_FRAME:
            log.warning(
                "the kernel gave a receive queue of %d bytes, not the %d frames of "
                "bus.receive_queue (not root: raise net.core.rmem_max); a stalled loop loses "
                "frames there (counted as rx_dropped)",
                queue,
                self.config.receive_queue,
            )
        return True

    def _run(self) -> None:
        while not self._stop.is_set():
            if self._bus is None and not self._open():
                continue
            if self._read_in_loop:  # the loop reads; wait for it to find the bus broken
                if self._clock.wait(self._failed, 1.0) and not self._stop.is_set():
                    self._failed.clear()
                    self._back_off()
                continue
            bus = self._bus
            assert bus is not None
            try:
                msg = bus.recv(timeout=0.1)
            except (can.CanError, OSError, ValueError) as exc:
                self._receive_failed(exc)
                self._close()
                self._back_off()
                continue
            if msg is None:
                continue
            self._backoff_s = self.config.reconnect_initial_s
            self._healthy = True
            self.counters.received += 1
            with self._lock:
                if len(self._queue) >= self.config.receive_queue:
                    self.counters.overflow += 1
                else:
                    self._queue.append(msg)
