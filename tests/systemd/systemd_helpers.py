"""Helpers of the systemd tests: what systemd itself says about the units, and waiting on it.

These tests run as root inside the systemd guest (systemd as PID 1, the project installed from
its wheel in /opt/roadest-can), started by the VM harness (``make test-systemd``). They use the
standard library only: the guest's Python has pytest but none of the checkout's test
dependencies, and the product under test is the installed ``roadest-can`` command, never the
checkout's sources.

Every assertion reads systemd's own state (``systemctl show``, ``journalctl``). Python under qemu
TCG is 13-50x slower than natively (the daemon's imports alone take about 8 s), so every wait is
a generous guard against a hang, never a timed assertion; the few bounds on time are derived
from a rule that the test states.
"""

from __future__ import annotations

import json
import os
import subprocess
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import TypeVar

UNIT = "roadest-can.service"
INTERFACE = "vcan0"
LINK_UNIT = f"roadest-can-link@{INTERFACE}.service"
UNIT_FILE = Path("/etc/systemd/system") / UNIT
CONFIG = Path("/etc/roadest-can/gateway.yaml")
#: the theta state under StateDirectory=roadest-can (DynamicUser: /var/lib/private/roadest-can)
STATE_FILE = Path("/var/lib/roadest-can/theta-state.json")
REPO = Path(__file__).resolve().parents[2]
#: the gateway config of the tests: the HIL config (a 100 Hz loop, as the emulated guest needs)
TEST_CONFIG = REPO / "configs" / "hil" / "gateway_100hz.yaml"
#: s; guards against a hang only: a start under TCG (imports, DBC, bus) takes 10-30 s
START_WAIT_S = 240.0
WAIT_S = 120.0
#: the properties the tests read
PROPERTIES = (
    "ActiveState",
    "SubState",
    "Result",
    "NRestarts",
    "MainPID",
    "StatusText",
    "InvocationID",
    "ExecMainCode",
    "ExecMainStatus",
    "WatchdogUSec",
    "RestartUSec",
    "UID",
)

T = TypeVar("T")


def run(*argv: str, check: bool = True, timeout_s: float = WAIT_S) -> subprocess.CompletedProcess:
    """Run a command; with ``check`` a non-zero exit fails with its output."""
    done = subprocess.run(
        list(argv), capture_output=True, text=True, timeout=timeout_s, check=False
    )
    if check and done.returncode != 0:
        raise AssertionError(
            f"{' '.join(argv)} exited {done.returncode}:\n{done.stdout}\n{done.stderr}"
        )
    return done


def show(unit: str = UNIT, properties: tuple[str, ...] = PROPERTIES) -> dict[str, str]:
    """``systemctl show -p ...`` as a dict."""
    out = run("systemctl", "show", unit, "-p", ",".join(properties)).stdout
    return dict(line.split("=", 1) for line in out.splitlines() if "=" in line)


_TIMESPAN_UNITS_S = {"us": 1e-6, "ms": 1e-3, "s": 1.0, "min": 60.0, "h": 3600.0}


def timespan_s(text: str) -> float:
    """A time span as ``systemctl show`` prints it (``2s``, ``1min 30s``, ``500ms``), in s."""
    total = 0.0
    for part in text.split():
        number = part.rstrip("abcdefghijklmnopqrstuvwxyz")
        total += float(number) * _TIMESPAN_UNITS_S[part[len(number) :] or "us"]
    return total


def monotonic_s() -> float:
    """CLOCK_MONOTONIC, the clock of systemd's ``*Monotonic`` timestamps and the journal's."""
    return time.clock_gettime(time.CLOCK_MONOTONIC)


def wait_for(
    what: str, probe: Callable[[], T | None], timeout_s: float = WAIT_S, poll_s: float = 0.2
) -> T:
    """The first true value of ``probe()``; fails naming ``what`` and the unit's state."""
    deadline = monotonic_s() + timeout_s
    while True:
        value = probe()
        if value:
            return value
        if monotonic_s() > deadline:
            raise AssertionError(
                f"not within {timeout_s:.0f} s: {what}\n{show()}\n{journal_text(UNIT, 40)}"
            )
        time.sleep(poll_s)


@dataclass(frozen=True)
class Entry:
    """One journal entry."""

    monotonic_s: float  #: when it was logged (CLOCK_MONOTONIC)
    message: str
    pid: int | None  #: the logging process (1: systemd about the unit)
    invocation: str  #: the unit invocation it belongs to ("" if none)


def _message(value: object) -> str:
    if isinstance(value, list):  # journalctl gives non-UTF-8 messages as a list of bytes
        return bytes(value).decode("utf-8", "replace")
    return str(value)


def journal(unit: str = UNIT, since_s: float | None = None) -> list[Entry]:
    """The journal entries of ``unit`` (its processes' and systemd's about it), oldest first."""
    out = run("journalctl", "-u", unit, "-o", "json", "--no-pager", "-q").stdout
    entries = []
    for line in out.splitlines():
        record = json.loads(line)
        pid = record.get("_PID")
        entry = Entry(
            int(record["__MONOTONIC_TIMESTAMP"]) / 1e6,
            _message(record.get("MESSAGE", "")),
            int(pid) if pid else None,
            record.get("_SYSTEMD_INVOCATION_ID") or record.get("INVOCATION_ID", ""),
        )
        if since_s is None or entry.monotonic_s >= since_s:
            entries.append(entry)
    return entries


def journal_text(unit: str = UNIT, lines: int = 40) -> str:
    return run("journalctl", "-u", unit, "-n", str(lines), "--no-pager", check=False).stdout


def first(entries: list[Entry], needle: str) -> Entry | None:
    return next((e for e in entries if needle in e.message), None)


def is_running(state: dict[str, str]) -> bool:
    return state["ActiveState"] == "active" and state["SubState"] == "running"


def wait_running(previous_pid: str | None = None, timeout_s: float = START_WAIT_S) -> dict:
    """Wait until the service is active (running), with a main PID other than ``previous_pid``."""

    def probe() -> dict[str, str] | None:
        state = show()
        if is_running(state) and state["MainPID"] not in ("0", previous_pid):
            return state
        return None

    return wait_for(f"{UNIT} active (running) again", probe, timeout_s)


def proc_status(pid: int) -> dict[str, str]:
    """``/proc/<pid>/status`` as a dict."""
    text = Path(f"/proc/{pid}/status").read_text()
    return {k: v.strip() for k, _, v in (line.partition(":") for line in text.splitlines())}


def candump(filter_spec: str, count: int, timeout_s: float = WAIT_S) -> list[str]:
    """``candump -L`` lines of ``filter_spec`` (``vcan0,300:7FF``): ``count`` frames or fewer."""
    done = run(
        "candump", "-L", "-n", str(count), "-T", str(int(timeout_s * 1000)), filter_spec,
        check=False, timeout_s=timeout_s + 30,
    )  # fmt: skip
    return done.stdout.splitlines()


def stats_field(status_text: str, key: str) -> str | None:
    """A ``key=value`` field of the daemon's stats line (its STATUS=)."""
    for word in status_text.split():
        name, sep, value = word.partition("=")
        if sep and name == key:
            return value
    return None


def install_test_config(text: str | None = None) -> None:
    """Put the tests' gateway config (or ``text``) where the unit reads it."""
    CONFIG.write_text(TEST_CONFIG.read_text() if text is None else text)
    os.chmod(CONFIG, 0o644)


def wait_unit_finished(unit: str, timeout_s: float) -> dict[str, str]:
    """Wait until a transient unit (RemainAfterExit=yes) has run and exited; its last state."""

    def probe() -> dict[str, str] | None:
        state = show(unit, ("ActiveState", "SubState", "Result", "ExecMainStatus"))
        if state["SubState"] == "exited" or state["ActiveState"] == "failed":
            return state
        return None

    return wait_for(f"{unit} finished", probe, timeout_s)
