"""The socket receive queue helpers on a real kernel socket (UDP: this kernel has no AF_CAN; the
options are the socket layer's, the same for a CAN_RAW socket). On vcan in the VM the gateway's
``rx_dropped`` count is checked by tests/vcan/test_hil_car.py."""

from __future__ import annotations

import socket

import can

from roadest_can.protocol.socket_queue import (
    enlarge_socket_queue,
    kernel_drops,
    socket_drops,
)


def _pair() -> tuple[socket.socket, socket.socket]:
    rx = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    rx.bind(("127.0.0.1", 0))
    tx = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    return rx, tx


def test_a_full_queue_counts_what_the_kernel_dropped() -> None:
    rx, tx = _pair()
    try:
        rx.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 4096)  # a few datagrams
        assert socket_drops(rx) == 0
        for _ in range(200):
            tx.sendto(b"x" * 64, rx.getsockname())
        queued = 0
        rx.setblocking(False)
        while True:
            try:
                rx.recv(64)
            except BlockingIOError:
                break
            queued += 1
        dropped = socket_drops(rx)
        assert dropped is not None and dropped > 0
        assert queued + dropped == 200
    finally:
        rx.close()
        tx.close()


def test_an_enlarged_queue_holds_what_the_default_drops() -> None:
    rx, tx = _pair()
    try:
        before = rx.getsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF)
        after = enlarge_socket_queue(rx, 4 * before)
        assert after == rx.getsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF) > before
    finally:
        rx.close()
        tx.close()


def test_no_count_without_a_kernel_socket() -> None:
    bus = can.Bus(interface="virtual", channel="socket-queue-test")
    try:
        assert kernel_drops(bus) is None
        assert kernel_drops(None) is None
    finally:
        bus.shutdown()


def test_the_link_counts_kernel_drops_over_its_sockets() -> None:
    """BusLink.kernel_dropped: the open socket's drops plus those of sockets it closed."""
    import dataclasses

    from roadest_can.gateway.buslink import BusLink
    from roadest_can.gateway.config import BusConfig

    rx, tx = _pair()
    rx.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 4096)
    for _ in range(100):
        tx.sendto(b"x" * 64, rx.getsockname())
    dropped = socket_drops(rx)
    assert dropped
    bus = can.Bus(interface="virtual", channel="socket-queue-link")
    bus.socket = rx  # type: ignore[attr-defined]  # what a SocketCAN bus holds
    config = dataclasses.replace(BusConfig(), interface="virtual", channel="socket-queue-link")
    link = BusLink(config, None, open_bus=lambda: bus)
    link._bus = bus  # opened, as the link's thread would
    try:
        assert link.kernel_dropped() == dropped
        link._close()  # a reopen: the closed socket's drops stay counted
        assert link.kernel_dropped() == dropped
    finally:
        rx.close()
        tx.close()
