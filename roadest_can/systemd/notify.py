"""The systemd notify protocol (``sd_notify(3)``) without libsystemd.

systemd hands a ``Type=notify`` service the address of an ``AF_UNIX`` datagram socket in
``NOTIFY_SOCKET`` (a path, or an abstract name written with a leading ``@``); the service sends
newline-separated ``KEY=value`` assignments to it: ``READY=1`` once it serves, ``WATCHDOG=1`` as the
keep-alive when ``WatchdogSec=`` is set (systemd passes it as ``WATCHDOG_USEC``), ``STATUS=`` free
text for ``systemctl status``, ``RELOADING=1`` and ``STOPPING=1`` around a reload and the shutdown.

Outside systemd (``NOTIFY_SOCKET`` unset) every call is a no-op. A failed send never raises into the
daemon loop: it returns ``False`` and is logged once, then once more when sending works again.
"""

from __future__ import annotations

import logging
import os
import socket
import time
from collections.abc import Mapping

log = logging.getLogger(__name__)

NOTIFY_SOCKET_VAR = "NOTIFY_SOCKET"
WATCHDOG_USEC_VAR = "WATCHDOG_USEC"
WATCHDOG_PID_VAR = "WATCHDOG_PID"


def notify_address(env: Mapping[str, str] | None = None) -> str | None:
    """The address in ``NOTIFY_SOCKET`` (abstract names as ``"\\0name"``); None if unusable."""
    env = os.environ if env is None else env
    value = env.get(NOTIFY_SOCKET_VAR, "")
    if not value:
        return None
    if value.startswith("@"):
        return "\0" + value[1:]
    if value.startswith("/"):
        return value
    # systemd 254+ may also pass "vsock:CID:PORT" (notify from a VM); not needed on a gateway.
    log.warning(
        "%s=%r is not a unix socket address; systemd notify disabled", NOTIFY_SOCKET_VAR, value
    )
    return None


def watchdog_interval_s(
    env: Mapping[str, str] | None = None, pid: int | None = None
) -> float | None:
    """How often to send ``WATCHDOG=1``: half of ``WATCHDOG_USEC``, in seconds; None if no watchdog.

    ``WATCHDOG_PID``, when set, names the process the watchdog is meant for; any other process gets
    None (a child that inherited the environment must not feed its parent's watchdog).
    """
    env = os.environ if env is None else env
    pid = os.getpid() if pid is None else pid
    usec_text = env.get(WATCHDOG_USEC_VAR, "")
    if not usec_text:
        return None
    pid_text = env.get(WATCHDOG_PID_VAR, "")
    if pid_text:
        try:
            if int(pid_text) != pid:
                return None
        except ValueError:
            log.warning("%s=%r is not a pid; watchdog disabled", WATCHDOG_PID_VAR, pid_text)
            return None
    try:
        usec = int(usec_text)
    except ValueError:
        usec = 0
    if usec <= 0:
        log.warning(
            "%s=%r is not a positive integer; watchdog disabled", WATCHDOG_USEC_VAR, usec_text
        )
        return None
    return usec / 2 / 1e6


def monotonic_usec() -> int:
    """``CLOCK_MONOTONIC`` in microseconds, the clock ``MONOTONIC_USEC=`` is read against."""
    return time.clock_gettime_ns(time.CLOCK_MONOTONIC) // 1000


class Notifier:
    """Sends notify messages to the service manager; a no-op when there is none."""

    def __init__(self, address: str | None) -> None:
        #: socket address ("/run/systemd/notify" or "\0abstract"), None when disabled
        self.address = address
        self._sock: socket.socket | None = None
        self._failures = 0  # consecutive failed sends since the last success
        #: every send that failed, for diagnostics
        self.failed_total = 0

    @classmethod
    def from_environ(cls, env: Mapping[str, str] | None = None) -> Notifier:
        return cls(notify_address(env))

    @property
    def enabled(self) -> bool:
        return self.address is not None

    def notify(self, *assignments: str) -> bool:
        """Send ``KEY=value`` assignments in one datagram; True if delivered (False if disabled)."""
        if self.address is None or not assignments:
            return False
        for item in assignments:
            if "=" not in item or "\n" in item:
                raise ValueError(f"not a single KEY=value assignment: {item!r}")
        payload = "\n".join(assignments).encode("utf-8")
        try:
            if self._sock is None:
                sock = socket.socket(socket.AF_UNIX, socket.SOCK_DGRAM | socket.SOCK_CLOEXEC)
                sock.setblocking(False)  # a full receive queue must not stall the daemon loop
                self._sock = sock
            self._sock.sendto(payload, self.address)
        except OSError as exc:
            self.failed_total += 1
            self._failures += 1
            if self._failures == 1:
                log.warning("systemd notify to %r failed: %s", self.address, exc)
            elif self._failures % 1000 == 0:
                log.warning("systemd notify still failing (%d times): %s", self._failures, exc)
            return False
        if self._failures:
            log.info("systemd notify works again after %d failed sends", self._failures)
            self._failures = 0
        return True

    def ready(self, status: str | None = None) -> bool:
        """``READY=1``: startup finished (the bus is open and frames are being served)."""
        return self.notify("READY=1", *self._status(status))

    def watchdog(self) -> bool:
        """``WATCHDOG=1``: the keep-alive. Prefer :class:`Watchdog`, which knows when it is due."""
        return self.notify("WATCHDOG=1")

    def status(self, text: str) -> bool:
        """``STATUS=``: one line shown by ``systemctl status``."""
        return self.notify(*self._status(text))

    def reloading(self, monotonic_usec_now: int | None = None, status: str | None = None) -> bool:
        """``RELOADING=1`` with ``MONOTONIC_USEC=`` (systemd 253+ requires it for notify-reload).

        Send :meth:`ready` when the reload is done.
        """
        now_usec = monotonic_usec() if monotonic_usec_now is None else monotonic_usec_now
        return self.notify("RELOADING=1", f"MONOTONIC_USEC={now_usec}", *self._status(status))

    def stopping(self, status: str | None = None) -> bool:
        """``STOPPING=1``: the shutdown has begun."""
        return self.notify("STOPPING=1", *self._status(status))

    def close(self) -> None:
        if self._sock is not None:
            self._sock.close()
            self._sock = None

    def __enter__(self) -> Notifier:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    @staticmethod
    def _status(text: str | None) -> tuple[str, ...]:
        if text is None:
            return ()
        return ("STATUS=" + " ".join(text.splitlines()),)


class Watchdog:
    """Feeds the systemd watchdog from the daemon loop, and only from it.

    The loop calls :meth:`tick` every iteration with its own monotonic time; ``WATCHDOG=1`` goes out
    on the first tick and then once per interval. There is no thread: when the loop stalls, the
    keep-alive stops and systemd restarts the service after ``WatchdogSec=``.
    """

    def __init__(self, notifier: Notifier, interval_s: float | None) -> None:
        if interval_s is not None and not interval_s > 0:
            raise ValueError(f"watchdog interval must be positive, got {interval_s!r} s")
        self.notifier = notifier
        #: seconds between keep-alives (half of WatchdogSec=), None when there is no watchdog
        self.interval_s = interval_s if notifier.enabled else None
        self._due_s: float | None = None
        #: keep-alives delivered
        self.sent = 0

    @classmethod
    def from_environ(
        cls, notifier: Notifier, env: Mapping[str, str] | None = None, pid: int | None = None
    ) -> Watchdog:
        return cls(notifier, watchdog_interval_s(env, pid))

    @property
    def enabled(self) -> bool:
        return self.interval_s is not None

    def tick(self, now_s: float) -> bool:
        """Send ``WATCHDOG=1`` if due at monotonic time ``now_s``; True if one was delivered."""
        if self.interval_s is None:
            return False
        if self._due_s is not None and now_s < self._due_s:
            return False
        if self._due_s is None:
            self._due_s = now_s + self.interval_s
        else:
            # Drift-free cadence; after a stall, restart from now instead of sending a burst.
            self._due_s += self.interval_s
            if self._due_s <= now_s:
                self._due_s = now_s + self.interval_s
        delivered = self.notifier.watchdog()
        self.sent += int(delivered)
        return delivered
