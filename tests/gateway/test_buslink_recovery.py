"""The bus link: receiving in both modes, and the bus going away and coming back (the link counts
it, reopens with backoff, recovers).

python-can's virtual bus cannot fail, so a thin wrapper makes it: while ``down`` is set, opening
raises and so do recv and send (as SocketCAN does with ENETDOWN when the interface goes down).
The real-interface version of these tests runs on vcan in tests/vcan.
"""

from __future__ import annotations

import dataclasses
import errno
import os
import threading
import time

import can
import pytest

from roadest_can.errors import ConfigError
from roadest_can.gateway.buslink import BusLink
from roadest_can.gateway.config import BusConfig, ReceiveMode, load_gateway_config


class FakeClock:
    """The link's clock in these tests: its waits take no time (they only yield to the other
    threads for at most 1 ms), and each advances the fake time by the whole timeout."""

    def __init__(self) -> None:
        self.now_s = 0.0
        self.waits: list[float] = []
        self._lock = threading.Lock()

    def monotonic_s(self) -> float:
        return self.now_s

    def wait(self, event: threading.Event, timeout_s: float) -> bool:
        with self._lock:
            self.waits.append(timeout_s)
            self.now_s += timeout_s
        return event.wait(0.001)


class FlakyBus:
    down = False
    refuse_send = 0  #: only sending fails, with this errno (ENOBUFS: a full transmit queue)

    def __init__(self, channel: str) -> None:
        if FlakyBus.down:
            raise can.CanInterfaceNotImplementedError("interface is down")
        self.inner = can.Bus(interface="virtual", channel=channel)

    def recv(self, timeout: float) -> can.Message | None:
        if FlakyBus.down:
            raise can.CanOperationError("Network is down", error_code=errno.ENETDOWN)
        return self.inner.recv(timeout)

    def send(self, msg: can.Message, timeout: float | None = None) -> None:
        if FlakyBus.down:
            raise can.CanOperationError("Network is down", error_code=errno.ENETDOWN)
        if FlakyBus.refuse_send:
            raise can.CanOperationError(os.strerror(FlakyBus.refuse_send), FlakyBus.refuse_send)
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


class Received:
    """What the loop would have drained from ``link`` so far."""

    def __init__(self, link: BusLink) -> None:
        self.link = link
        self.frames: list[can.Message] = []

    def count(self) -> int:
        self.frames += self.link.drain()
        return len(self.frames)


@pytest.fixture(params=list(ReceiveMode))
def link(request):
    FlakyBus.down, FlakyBus.refuse_send = False, 0
    config = dataclasses.replace(
        BusConfig(), interface="virtual", channel="flaky", reconnect_initial_s=0.5,
        reconnect_max_s=4.0, receive=ReceiveMode(request.param),
    )  # fmt: skip
    link = BusLink(config, None, open_bus=lambda: FlakyBus(config.channel), clock=FakeClock())
    link.start()
    assert link.wait_open(5.0)
    yield link
    link.stop()
    FlakyBus.down, FlakyBus.refuse_send = False, 0


def test_link_survives_the_bus_going_down_and_recovers(link):
    peer = can.Bus(interface="virtual", channel="flaky")
    received = Received(link)
    try:
        msg = can.Message(arbitration_id=0x100, is_extended_id=False, data=b"\x01" * 5)
        peer.send(msg)
        assert wait_for(lambda: received.count() == 1)
        assert link.healthy and link.counters.received == 1

        FlakyBus.down = True
        assert wait_for(lambda: received.count() == 1 and not link.healthy)  # drain: no raise
        assert not link.send(msg)  # refused, counted, no exception
        assert wait_for(lambda: link.counters.open_failures >= 2)  # retrying with backoff
        assert link.counters.receive_errors >= 1
        assert link.counters.send_errors >= 1

        FlakyBus.down = False
        assert wait_for(lambda: link.counters.opens >= 2)
        peer.send(msg)
        assert wait_for(lambda: received.count() == 2)
        assert link.healthy
        assert link.send(msg)
        assert link.counters.received == 2
    finally:
        peer.shutdown()


def test_a_failed_send_shows_until_a_frame_or_a_send_goes_through(link):
    """A refused send marks the bus unhealthy; reading an empty bus does not hide it."""
    peer = can.Bus(interface="virtual", channel="flaky")
    received = Received(link)
    msg = can.Message(arbitration_id=0x100, is_extended_id=False, data=b"\x01" * 5)
    try:
        FlakyBus.refuse_send = errno.ENOBUFS
        assert not link.send(msg)
        FlakyBus.refuse_send = 0
        assert received.count() == 0
        assert not link.healthy
        peer.send(msg)
        assert wait_for(lambda: received.count() == 1)
        assert link.healthy
        FlakyBus.refuse_send = errno.ENOBUFS
        assert not link.send(msg) and not link.healthy
        FlakyBus.refuse_send = 0
        assert link.send(msg) and link.healthy
    finally:
        peer.shutdown()


@pytest.mark.parametrize("link", ["loop"], indirect=True)
def test_a_reopened_link_is_healthy_only_once_a_send_goes_through(link):
    """While the link is down, the loop-read link reopens the bus at each failed send: the bus
    opens, but the link must not report healthy until it works (no status flapping)."""
    msg = can.Message(arbitration_id=0x300, is_extended_id=False, data=bytes(8))
    FlakyBus.refuse_send = errno.ENETDOWN
    assert not link.send(msg)
    assert wait_for(lambda: link.counters.opens == 2)
    assert not link.healthy
    FlakyBus.refuse_send = 0
    assert link.send(msg) and link.healthy


@pytest.mark.parametrize("link", ["loop"], indirect=True)  # a receive thread sees it first
@pytest.mark.parametrize(("error", "reopened"), [(errno.ENETDOWN, True), (errno.ENOBUFS, False)])
def test_a_send_that_finds_the_link_gone_reopens_it_in_loop_mode(link, error, reopened):
    """The kernel reports a link going down once, to the first call on the socket; when that is
    a send, the loop-read link must still reopen the bus (a busy bus, ENOBUFS, is not gone)."""
    msg = can.Message(arbitration_id=0x300, is_extended_id=False, data=bytes(8))
    FlakyBus.refuse_send = error
    assert not link.send(msg)
    FlakyBus.refuse_send = 0
    if reopened:
        assert wait_for(lambda: link.counters.opens == 2)
    else:  # the bus stays open: nothing asks the link's thread to reopen it (no waiting)
        assert not link._failed.is_set() and link.counters.opens == 1
    assert link.send(msg) and link.counters.send_errors == 1


def send_ids(peer: can.BusABC, ids) -> None:
    for can_id in ids:
        peer.send(can.Message(arbitration_id=can_id, is_extended_id=False, data=b""))


def open_link(channel: str, receive: str, filters=None, receive_queue: int = 8192) -> BusLink:
    config = dataclasses.replace(
        BusConfig(), interface="virtual", channel=channel, receive=ReceiveMode(receive),
        receive_queue=receive_queue,
    )  # fmt: skip
    link = BusLink(config, filters)
    link.start()
    assert link.wait_open(5.0)
    return link


def test_the_loop_reads_at_most_receive_queue_frames_a_tick_and_loses_none():
    link = open_link("per-tick", "loop", receive_queue=16)
    peer = can.Bus(interface="virtual", channel="per-tick")
    try:
        send_ids(peer, range(100))
        ticks = [link.drain() for _ in range(8)]
        assert [len(t) for t in ticks] == [16] * 6 + [4, 0]
        assert [f.arbitration_id for t in ticks for f in t] == list(range(100))
        assert link.counters.received == 100 and link.counters.overflow == 0
        assert link.thread is not None and link.thread.name == "can-open"
    finally:
        peer.shutdown()
        link.stop()


@pytest.mark.parametrize(
    ("receive", "expected_ids"),
    [("loop", [0x555, 0x100, 0x555, 0x101]), ("thread", [0x100, 0x101])],
)
def test_id_filters_go_to_the_bus_only_where_a_nonblocking_read_survives_them(
    receive, expected_ids
):
    """python-can filters the virtual bus in Python, and ``recv(timeout=0)`` returns None at the
    first frame it filters out: in ``loop`` mode the gate does the filtering instead, so a foreign
    frame does not end the tick's read and strand the frames behind it."""
    filters = [{"can_id": 0x100, "can_mask": 0x7FF}, {"can_id": 0x101, "can_mask": 0x7FF}]
    link = open_link(f"filters-{receive}", receive, filters)
    peer = can.Bus(interface="virtual", channel=f"filters-{receive}")
    received = Received(link)
    try:
        send_ids(peer, (0x555, 0x100, 0x555, 0x101))
        assert wait_for(lambda: received.count() >= len(expected_ids))
        time.sleep(0.05)
        received.count()
        assert [f.arbitration_id for f in received.frames] == expected_ids
    finally:
        peer.shutdown()
        link.stop()


def test_receive_mode_is_checked(tmp_path):
    path = tmp_path / "gateway.yaml"
    path.write_text("bus:\n  receive: poll\n")
    with pytest.raises(ConfigError) as caught:
        load_gateway_config(path)
    assert str(caught.value) == f"{path}: bus.receive: 'poll' is not one of: loop, thread"


def test_receive_queue_is_bounded_and_counts_overflow():
    link = open_link("bounded", "thread", receive_queue=16)
    peer = can.Bus(interface="virtual", channel="bounded")
    try:
        send_ids(peer, range(100))
        assert wait_for(lambda: link.counters.received == 100)
        frames = link.drain()
        assert len(frames) == 16
        assert [f.arbitration_id for f in frames] == list(range(16))  # oldest kept
        assert link.counters.overflow == 84
    finally:
        peer.shutdown()
        link.stop()


@pytest.mark.parametrize("receive", list(ReceiveMode))
def test_the_backoff_doubles_up_to_its_maximum_on_the_links_clock(receive):
    """Opening fails while the bus is down: the waits between attempts are 0.5, 1, 2, 4, 4 s of
    the link's clock (a fake one here: 11.5 s of backoff in a few ms), then it opens at once."""
    FlakyBus.down = True
    clock = FakeClock()
    config = dataclasses.replace(
        BusConfig(), interface="virtual", channel="backoff", reconnect_initial_s=0.5,
        reconnect_max_s=4.0, receive=receive,
    )  # fmt: skip
    link = BusLink(config, None, open_bus=lambda: FlakyBus(config.channel), clock=clock)
    try:
        link.start()
        assert wait_for(lambda: link.counters.open_failures >= 5)
        FlakyBus.down = False
        assert link.wait_open(5.0)
        assert clock.waits[:5] == [0.5, 1.0, 2.0, 4.0, 4.0]
        assert link.counters.opens == 1
    finally:
        FlakyBus.down = False
        link.stop()
