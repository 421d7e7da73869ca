"""The kernel's receive queue of a SocketCAN socket: its size, and the frames it dropped.

A reader that reads the bus once per tick (the gateway's ``loop`` mode) or a starved scorer keeps
frames waiting in the socket's kernel queue. The kernel's default (``net.core.rmem_default``,
212992 bytes) holds a few hundred CAN frames: a process descheduled for a second at a few hundred
frames a second loses frames there, and nothing in python-can says so. So the queue is enlarged
(``SO_RCVBUFFORCE`` as root, else ``SO_RCVBUF``, which the kernel caps at ``net.core.rmem_max``)
and what it still drops is read from the socket's drop counter (``SO_MEMINFO``, the count
``SO_RXQ_OVFL`` reports, without ancillary data on every read).
"""

from __future__ import annotations

import socket
import struct
import sys

import can

#: bytes of kernel memory one queued CAN frame takes (skb truesize, rounded up; CAN FD too)
BYTES_PER_FRAME = 1024
#: socket option SO_RCVBUFFORCE (asm-generic/socket.h; Python's socket module does not define it):
#: SO_RCVBUF beyond net.core.rmem_max, for a process with CAP_NET_ADMIN
SO_RCVBUFFORCE = 33
#: socket option SO_MEMINFO (asm-generic/socket.h) and the index of SK_MEMINFO_DROPS in its answer
SO_MEMINFO = 55
SK_MEMINFO_DROPS = 8
_MEMINFO_FORMAT = "9I"


def _socket_of(bus: can.BusABC) -> socket.socket | None:
    sock = getattr(bus, "socket", None)
    return sock if isinstance(sock, socket.socket) else None


def enlarge_receive_queue(bus: can.BusABC, frames: int) -> int | None:
    """Ask for a kernel receive queue of ``frames`` frames on a SocketCAN bus; the queue's size
    in bytes after it (the kernel's figure), None on another interface (they have their own)."""
    sock = _socket_of(bus)
    return None if sock is None else enlarge_socket_queue(sock, frames * BYTES_PER_FRAME)


def enlarge_socket_queue(sock: socket.socket, size_bytes: int) -> int:
    """``SO_RCVBUFFORCE`` (root), else ``SO_RCVBUF``; the queue's size in bytes after it."""
    options = (SO_RCVBUFFORCE, socket.SO_RCVBUF) if sys.platform == "linux" else (socket.SO_RCVBUF,)
    for option in options:
        try:
            sock.setsockopt(socket.SOL_SOCKET, option, size_bytes)
            break
        except OSError:
            continue
    return int(sock.getsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF))


def kernel_drops(bus: can.BusABC | None) -> int | None:
    """Frames the kernel dropped on the bus's socket since it opened (queue full); None where
    there is no such count (not SocketCAN, the bus closed, a kernel without SO_MEMINFO)."""
    sock = None if bus is None else _socket_of(bus)
    return None if sock is None else socket_drops(sock)


def socket_drops(sock: socket.socket) -> int | None:
    try:
        raw = sock.getsockopt(socket.SOL_SOCKET, SO_MEMINFO, struct.calcsize(_MEMINFO_FORMAT))
    except OSError:
        return None
    if len(raw) < struct.calcsize(_MEMINFO_FORMAT):
        return None
    return int(struct.unpack(_MEMINFO_FORMAT, raw)[SK_MEMINFO_DROPS])
