"""Root conftest of the test suite.

The ``vcan``-marked tests need a real SocketCAN ``vcan0``: the plugin runs them natively when this
machine has one, otherwise inside the project's qemu VM, reporting each as passed or failed
(see :mod:`roadest_vm.pytest_plugin` in ``tools/``; ``ROADEST_VCAN=auto|native|vm`` forces a route).

Every test must clean up after itself, as python-can's suite demands: a test that leaves a CAN
bus open or a thread running fails (:func:`no_leaked_buses_or_threads`).
"""

from __future__ import annotations

import threading
import time
from collections.abc import Iterator
from typing import Any

import can
import pytest

pytest_plugins = ["roadest_vm.pytest_plugin"]

#: s; how long a test's threads may take to finish after it returned (a bus link's join, say)
THREAD_GRACE_S = 2.0

#: every bus made during the running test (strong references: a bus dropped unclosed is found too)
_buses_made: list[can.BusABC] = []
_bus_init = can.BusABC.__init__


def _tracking_init(self: can.BusABC, *args: Any, **kwargs: Any) -> None:
    _buses_made.append(self)
    _bus_init(self, *args, **kwargs)


can.BusABC.__init__ = _tracking_init  # type: ignore[method-assign]


def _running_threads() -> set[threading.Thread]:
    return {t for t in threading.enumerate() if t.is_alive()}


@pytest.fixture(autouse=True)
def no_leaked_buses_or_threads() -> Iterator[None]:
    """Fail the test if it leaves a bus not shut down, or a thread it started still running."""
    threads_before = _running_threads()
    _buses_made.clear()
    yield
    deadline = time.monotonic() + THREAD_GRACE_S
    while (leaked := _running_threads() - threads_before) and time.monotonic() < deadline:
        time.sleep(0.02)
    buses = [bus for bus in _buses_made if not getattr(bus, "_is_shutdown", True)]
    _buses_made.clear()
    for bus in buses:
        bus.shutdown()  # do not let it leak into the next test as well
    problems = []
    if leaked:
        problems.append(f"threads still running: {sorted(t.name for t in leaked)}")
    if buses:
        problems.append(f"buses not shut down: {[bus.channel_info for bus in buses]}")
    if problems:
        pytest.fail("test left resources behind: " + "; ".join(problems), pytrace=False)
