"""The enlarged kernel receive queue of a bus socket (gateway/receive_queue.py)."""

from __future__ import annotations

import os
import socket
from pathlib import Path

import can

from roadest_can.gateway.receive_queue import RECEIVE_QUEUE_BYTES, enlarge_receive_queue


class SocketBus:
    """A stand-in with what the function uses of a SocketcanBus: a ``socket``, ``channel_info``
    (this kernel has no AF_CAN; SO_RCVBUF works the same on any socket)."""

    channel_info = "test socket"

    def __init__(self) -> None:
        self.socket = socket.socket(socket.AF_UNIX, socket.SOCK_DGRAM)


def test_a_socket_gets_the_queue_asked_for_or_the_systems_maximum():
    bus = SocketBus()
    try:
        default = bus.socket.getsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF)
        granted = enlarge_receive_queue(bus)  # type: ignore[arg-type]
        assert granted == bus.socket.getsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF)
        # the kernel doubles what it grants (bookkeeping); without privilege it caps SO_RCVBUF
        # at net.core.rmem_max, with it (SO_RCVBUFFORCE) it grants the size asked for
        rmem_max = int(Path("/proc/sys/net/core/rmem_max").read_text())
        expected = RECEIVE_QUEUE_BYTES if os.geteuid() == 0 else min(RECEIVE_QUEUE_BYTES, rmem_max)
        assert granted == 2 * expected
        assert granted > default
    finally:
        bus.socket.close()


def test_a_bus_without_a_socket_is_left_as_it_is():
    bus = can.Bus(interface="virtual", channel="receive-queue-test")
    try:
        assert enlarge_receive_queue(bus) is None
    finally:
        bus.shutdown()
