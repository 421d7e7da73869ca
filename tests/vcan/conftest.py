"""Fixtures of the vcan tests: SocketCAN buses on vcan0 and can-utils as real peers.

These tests run on a real kernel CAN stack (natively, or in the VM that the root conftest's plugin
boots); inside the emulated VM Python is 13-50x slower than native, so they assert behaviour and
content, never timing.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator
from pathlib import Path

import can
import pytest
from vcan_helpers import CHANNEL, Candump, ip_link


@pytest.fixture
def vcan0() -> Iterator[str]:
    """The channel name; the link is up again after the test whatever it did."""
    yield CHANNEL
    state = (Path("/sys/class/net") / CHANNEL / "operstate").read_text().strip()
    if state == "down":
        ip_link("set", CHANNEL, "up")


@pytest.fixture
def open_bus(vcan0: str) -> Iterator[Callable[..., can.BusABC]]:
    """``open_bus(**kwargs)``: a socketcan bus on vcan0, shut down after the test."""
    buses: list[can.BusABC] = []

    def factory(**kwargs: object) -> can.BusABC:
        bus = can.Bus(interface="socketcan", channel=vcan0, **kwargs)
        buses.append(bus)
        return bus

    yield factory
    for bus in buses:
        bus.shutdown()


@pytest.fixture
def candump(vcan0: str, open_bus: Callable[..., can.BusABC]) -> Iterator[Candump]:
    """A listening ``candump -L vcan0``; ``candump.stop()`` returns what it recorded."""
    recorder = Candump(vcan0, open_bus())
    try:
        recorder.wait_listening()
        yield recorder
    finally:
        recorder.close()
