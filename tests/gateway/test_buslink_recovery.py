"""The bus going away and coming back: the link counts it, reopens with backoff, recovers.

python-can's virtual bus cannot fail, so a thin wrapper makes it: while ``down`` is set, opening
raises and so do recv and send (as SocketCAN does with ENETDOWN when the interface goes down).
The real-interface version of this test runs on vcan in tests/vcan.
"""

from __future__ import annotations

import dataclasses
import time

import can
import pytest

from roadest_can.gateway.buslink import BusLink
from roadest_can.gateway.config import BusConfig


class FlakyBus:
    down = False

    def __init__(self, channel: str) -> None:
        if FlakyBus.down:
            raise can.CanInterfaceNotImplementedError("interface is down")
        self.inner = can.Bus(interface="virtual", channel=channel)

    def recv(self, timeout: float) -> can.Message | None:
        if FlakyBus.down:
            raise can.CanOperationError("Network is down", error_code=100)
        return self.inner.recv(timeout)

    def send(self, msg: can.Message, timeout: float | None = None) -> None:
        if FlakyBus.down:
            raise can.CanOperationError("Network is down", error_code=100)
        self.inner.send(msg, timeout)

    def shutdown(self) -> None:
        self.inner.shutdown()


def wait_for(condition, timeout_s: float = 5.0) -> bool:
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        if condition():
            return True
        time.sleep(0.01)
    return False


@pytest.fixture
def link():
    FlakyBus.down = False
    config = dataclasses.replace(
        BusConfig(), interface="virtual", channel="flaky", reconnect_initial_s=0.02,
        reconnect_max_s=0.1,
    )  # fmt: skip
    link = BusLink(config, None, open_bus=lambda: FlakyBus(config.channel))
    link.start()
    assert link.wait_open(5.0)
    yield link
    link.stop()
    FlakyBus.down = False


def test_link_survives_the_bus_going_down_and_recovers(link):
    peer = can.Bus(interface="virtual", channel="flaky")
    try:
        msg = can.Message(arbitration_id=0x100, is_extended_id=False, data=b"\x01" * 5)
        peer.send(msg)
        assert wait_for(lambda: link.counters.received == 1)
        assert link.healthy

        FlakyBus.down = True
        assert wait_for(lambda: not link.healthy)
        assert not link.send(msg)  # refused, counted, no exception
        assert wait_for(lambda: link.counters.open_failures >= 2)  # retrying with backoff
        assert link.counters.receive_errors >= 1
        assert link.counters.send_errors >= 1

        FlakyBus.down = False
        assert wait_for(lambda: link.healthy and link.counters.opens >= 2)
        peer.send(msg)
        assert wait_for(lambda: link.counters.received == 2)
        assert link.send(msg)
        assert len(link.drain()) == 2
    finally:
        peer.shutdown()


def test_receive_queue_is_bounded_and_counts_overflow():
    config = dataclasses.replace(BusConfig(), interface="virtual", channel="bounded",
                                 receive_queue=16)  # fmt: skip
    link = BusLink(config, None)
    link.start()
    peer = can.Bus(interface="virtual", channel="bounded")
    try:
        assert link.wait_open(5.0)
        for k in range(100):
            peer.send(can.Message(arbitration_id=k, is_extended_id=False, data=b""))
        assert wait_for(lambda: link.counters.received == 100)
        frames = link.drain()
        assert len(frames) == 16
        assert [f.arbitration_id for f in frames] == list(range(16))  # oldest kept
        assert link.counters.overflow == 84
    finally:
        peer.shutdown()
        link.stop()
