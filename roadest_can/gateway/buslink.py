"""The gateway's connection to its CAN bus: a receive thread, a bounded queue, reconnects.

The estimator loop never blocks on the bus: a background thread reads frames into a bounded
queue (overflow is counted, the oldest frames are kept), and sending never waits. When the bus
goes away (interface down, bus-off, ENOBUFS, the adapter unplugged) the failure is counted and
logged, and the thread reopens the bus with exponential backoff until it returns.
"""

from __future__ import annotations

import logging
import threading
import time
from collections import deque
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import can

from roadest_can.gateway.config import BusConfig
from roadest_can.protocol.ratelimit import RateLimitedLog

log = logging.getLogger(__name__)


@dataclass
class BusCounters:
    received: int = 0
    overflow: int = 0  #: frames dropped because the queue was full
    sent: int = 0
    send_errors: int = 0
    receive_errors: int = 0
    opens: int = 0
    open_failures: int = 0


class BusLink:
    """``can.Bus`` built from config, read by a thread into a bounded queue."""

    def __init__(
        self,
        config: BusConfig,
        can_filters: Sequence[dict[str, Any]] | None,
        open_bus: Callable[[], can.BusABC] | None = None,
    ) -> None:
        """``open_bus`` replaces :meth:`open_bus` (the ``can.Bus`` of ``config``), e.g. with a
        wrapper that fails on demand in tests."""
        self.config = config
        self.can_filters = list(can_filters) if can_filters is not None else None
        self._open_bus = open_bus or self.open_bus
        self.counters = BusCounters()
        self._queue: deque[can.Message] = deque()
        self._lock = threading.Lock()
        self._stop = threading.Event()
        self._bus: can.BusABC | None = None
        self._opened = threading.Event()
        self._healthy = False
        self.rx_thread: threading.Thread | None = None  #: the receive thread, once started
        self._warn = RateLimitedLog(log, 5.0)

    # -- lifecycle -------------------------------------------------------------------------------
    def start(self) -> None:
        self.rx_thread = threading.Thread(target=self._run, name="can-rx", daemon=True)
        self.rx_thread.start()

    def wait_open(self, timeout_s: float) -> bool:
        """True once the bus has been opened at least once."""
        return self._opened.wait(timeout_s)

    def stop(self, timeout_s: float = 2.0) -> None:
        self._stop.set()
        if self.rx_thread is not None:
            self.rx_thread.join(timeout_s)
        self._close()

    @property
    def healthy(self) -> bool:
        """The bus is open and its last receive and send worked."""
        return self._healthy and self._bus is not None

    # -- data ------------------------------------------------------------------------------------
    def drain(self) -> list[can.Message]:
        """All frames received since the last call, oldest first."""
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
            self._warn.warning(
                "send", time.monotonic(), "CAN send failed (%s): %s", type(exc).__name__, exc
            )
            return False
        self.counters.sent += 1
        return True

    # -- thread ----------------------------------------------------------------------------------
    def open_bus(self) -> can.BusABC:
        """The ``can.Bus`` of the config, with the gate's filters."""
        kwargs: dict[str, Any] = {
            "interface": self.config.interface,
            "channel": self.config.channel,
            "fd": self.config.fd,
            "receive_own_messages": False,
        }
        if self.config.bitrate is not None:
            kwargs["bitrate"] = self.config.bitrate
        if self.can_filters is not None:
            kwargs["can_filters"] = self.can_filters
        return can.Bus(**kwargs)

    def _close(self) -> None:
        bus, self._bus = self._bus, None
        self._healthy = False
        if bus is not None:
            try:
                bus.shutdown()
            except (can.CanError, OSError) as exc:  # already gone
                log.debug("closing bus: %s", exc)

    def _run(self) -> None:
        backoff = self.config.reconnect_initial_s
        capacity = self.config.receive_queue
        while not self._stop.is_set():
            if self._bus is None:
                try:
                    self._bus = self._open_bus()
                except (can.CanError, OSError, ValueError) as exc:
                    self.counters.open_failures += 1
                    self._warn.warning(
                        "open",
                        time.monotonic(),
                        "cannot open CAN bus %s:%s (%s), retrying in %.1f s",
                        self.config.interface,
                        self.config.channel,
                        exc,
                        backoff,
                    )
                    self._stop.wait(backoff)
                    backoff = min(backoff * 2, self.config.reconnect_max_s)
                    continue
                self.counters.opens += 1
                self._healthy = True
                self._opened.set()
                log.info("CAN bus %s:%s open", self.config.interface, self.config.channel)
            try:
                msg = self._bus.recv(timeout=0.1)
            except (can.CanError, OSError, ValueError) as exc:
                self.counters.receive_errors += 1
                self._warn.warning(
                    "recv", time.monotonic(), "CAN receive failed (%s), reopening the bus", exc
                )
                self._close()
                self._stop.wait(backoff)
                backoff = min(backoff * 2, self.config.reconnect_max_s)
                continue
            if msg is None:
                continue
            backoff = self.config.reconnect_initial_s
            self._healthy = True
            self.counters.received += 1
            with self._lock:
                if len(self._queue) >= capacity:
                    self.counters.overflow += 1
                else:
                    self._queue.append(msg)
