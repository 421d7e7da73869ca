"""A larger kernel receive queue for a SocketCAN socket.

The kernel's default queue (net.core.rmem_default, about 200 kB) holds a few hundred CAN frames:
a process descheduled for a second on a busy gateway (or in an emulated test VM) at a few hundred
frames per second loses frames it could have read later, and the E2E counters then reject the
frames after the gap. A few MiB hold tens of seconds of a car bus's inputs.
"""

from __future__ import annotations

import logging
import socket

import can

log = logging.getLogger(__name__)

#: bytes of socket receive queue asked for (the kernel doubles it for its bookkeeping)
RECEIVE_QUEUE_BYTES = 4 << 20


def enlarge_receive_queue(bus: can.BusABC, size: int = RECEIVE_QUEUE_BYTES) -> int | None:
    """Ask for ``size`` bytes of receive queue on a SocketCAN ``bus``: SO_RCVBUFFORCE (root or
    CAP_NET_ADMIN), else SO_RCVBUF (capped by net.core.rmem_max). Returns the size the kernel
    granted, or None for a bus without a socket (python-can's other interfaces have their own
    queues)."""
    sock = getattr(bus, "socket", None)
    if not isinstance(sock, socket.socket):
        return None
    for option in (getattr(socket, "SO_RCVBUFFORCE", None), socket.SO_RCVBUF):
        if option is None:
            continue
        try:
            sock.setsockopt(socket.SOL_SOCKET, option, size)
            break
        except OSError:
            continue
    granted = int(sock.getsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF))
    log.debug("receive queue of %s: %d bytes", bus.channel_info, granted)
    return granted
