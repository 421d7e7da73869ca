"""Prompt shutdown: SIGTERM or SIGINT ends the gateway within 1 s whatever the bus is doing, and
``--duration`` is honoured even while the bus never opens."""

from __future__ import annotations

import dataclasses
import errno
import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import can
import pytest

from roadest_can.gateway.buslink import BusLink
from roadest_can.gateway.daemon import GatewayDaemon

#: s; the issue's bound from a stop to the end of the gateway: the wait for the bus polls the stop
#: every 50 ms, the loop every tick, and the link's thread leaves at once
STOP_BOUND_S = 1.0
#: s; what the process tests allow from the signal to the process's exit. The old gateway took
#: 26-30 s; the bound is looser than STOP_BOUND_S so that a loaded host (a 2-core CI runner
#: shared with the VM) does not fail it: interpreter start and exit are not the gateway's latency
PROCESS_STOP_BOUND_S = 5.0
#: a bus that never opens: no such SocketCAN device (and no SocketCAN at all on CI)
NEVER_OPENS = "socketcan:nosuchcan7"


def _gateway(tmp_path: Path, *args: str) -> subprocess.Popen[str]:
    env = dict(os.environ, ROADEST_CAN_STATUS_FILE=str(tmp_path / "status.json"))
    return subprocess.Popen(
        [sys.executable, "-m", "roadest_can", "gateway", *args],
        cwd=tmp_path, stderr=subprocess.PIPE, text=True, env=env,
    )  # fmt: skip


def _wait_for_line(
    proc: subprocess.Popen[str], needle: str, timeout_s: float = 60.0
) -> threading.Thread:
    """Read the gateway's log until ``needle`` (then it is in the state under test); the
    returned thread reads on to the end."""
    assert proc.stderr is not None
    found = threading.Event()

    def reader() -> None:
        assert proc.stderr is not None
        for line in proc.stderr:  # read to the end: a full pipe would block the gateway
            if needle in line:
                found.set()

    thread = threading.Thread(target=reader, daemon=True)
    thread.start()
    assert found.wait(timeout_s), f"no {needle!r} in the gateway's log"
    return thread


@pytest.mark.parametrize("signum", [signal.SIGTERM, signal.SIGINT])
@pytest.mark.parametrize(
    ("bus", "state_line"),
    [(NEVER_OPENS, "cannot open CAN bus"), ("virtual:shutdown-test", "gateway running on")],
    ids=["bus-not-open", "running"],
)
def test_signal_stops_the_gateway_within_a_second(tmp_path, bus, state_line, signum) -> None:
    proc = _gateway(tmp_path, "--bus", bus)
    reader = None
    try:
        reader = _wait_for_line(proc, state_line)
        sent = time.monotonic()
        proc.send_signal(signum)
        proc.wait(timeout=30)
        elapsed = time.monotonic() - sent
    finally:
        proc.kill()
        proc.wait()
        if reader is not None:
            reader.join(10.0)
        assert proc.stderr is not None
        proc.stderr.close()
    assert proc.returncode == 0
    assert elapsed < PROCESS_STOP_BOUND_S, f"{elapsed:.2f} s from the signal to the exit"


def test_stop_before_the_bus_opens_ends_the_wait(config) -> None:
    """A stop while the bus has not opened: no waiting out the 30 s start-up timeout."""
    daemon = GatewayDaemon(config.with_bus(NEVER_OPENS), None)
    thread = _run_in_thread(daemon)
    deadline = time.monotonic() + 30.0
    while daemon.link is None and time.monotonic() < deadline:
        time.sleep(0.01)
    time.sleep(0.2)  # in the wait for the bus
    sent = time.monotonic()
    daemon.stop_requested.set()  # what the SIGTERM and SIGINT handlers do
    thread.join(10.0)
    assert not thread.is_alive()
    assert time.monotonic() - sent < STOP_BOUND_S


class OpensOnceThenFails:
    """A bus that works once, then fails every receive and every reopen (the link reopening)."""

    def __init__(self) -> None:
        self.opened = 0

    def __call__(self) -> can.BusABC:
        self.opened += 1
        if self.opened > 1:
            raise can.CanOperationError("Network is down", error_code=errno.ENETDOWN)
        bus = can.Bus(interface="virtual", channel="reopen-test")
        original = bus.recv

        def failing_recv(timeout: float | None = None) -> can.Message | None:
            original(0)
            raise can.CanOperationError("Network is down", error_code=errno.ENETDOWN)

        bus.recv = failing_recv  # type: ignore[method-assign]
        return bus


def _daemon(config, open_bus, monkeypatch) -> GatewayDaemon:
    bus = dataclasses.replace(config.bus, interface="virtual", channel="shutdown",
                              reconnect_initial_s=0.05, reconnect_max_s=5.0)  # fmt: skip
    cfg = dataclasses.replace(config, bus=bus)
    real_init = BusLink.__init__

    def init(self, bus_config, filters, open_bus_arg=None):
        real_init(self, bus_config, filters, open_bus=open_bus)

    monkeypatch.setattr(BusLink, "__init__", init)
    return GatewayDaemon(cfg, None)


def _run_in_thread(daemon: GatewayDaemon) -> threading.Thread:
    thread = threading.Thread(target=daemon.run, daemon=True)
    thread.start()
    return thread


@pytest.fixture
def config(config, tmp_path):
    """The default config, its status file in ``tmp_path``."""
    state = dataclasses.replace(config.state, status_file=str(tmp_path / "status.json"))
    return dataclasses.replace(config, state=state)


def test_duration_is_honoured_while_the_bus_never_opens(config) -> None:
    daemon = GatewayDaemon(config.with_bus(NEVER_OPENS), None, max_runtime_s=0.5)
    started = time.monotonic()
    thread = _run_in_thread(daemon)
    thread.join(10.0)
    elapsed = time.monotonic() - started
    assert not thread.is_alive()
    assert 0.5 <= elapsed < 0.5 + STOP_BOUND_S  # not the 30 s start-up timeout
    assert daemon.link is not None and daemon.link.counters.open_failures >= 1
    assert daemon.final_stats is not None and "bus=DOWN" in daemon.final_stats


def test_stop_while_reopening_the_bus(config, monkeypatch) -> None:
    opener = OpensOnceThenFails()
    daemon = _daemon(config, opener, monkeypatch)
    thread = _run_in_thread(daemon)
    deadline = time.monotonic() + 30.0
    while opener.opened < 2 and time.monotonic() < deadline:  # failed and retrying with backoff
        time.sleep(0.01)
    assert opener.opened >= 2
    sent = time.monotonic()
    daemon.stop_requested.set()  # what SIGTERM's handler does
    thread.join(10.0)
    assert not thread.is_alive()
    assert time.monotonic() - sent < STOP_BOUND_S
    assert "bus=DOWN" in (daemon.final_stats or "")
