"""Fixtures of the systemd tests (inside the systemd guest; see systemd_helpers.py).

The tests run in the order of a gateway's life (install and start, privileges, the link, reload,
state across restarts, the watchdog, a flood, stop); each still brings the service to the state
it needs, so any one of them also runs alone.
"""

from __future__ import annotations

import itertools
import shutil
from collections.abc import Callable, Iterator
from pathlib import Path

import pytest
from systemd_helpers import (
    INTERFACE,
    START_WAIT_S,
    UNIT,
    install_test_config,
    is_running,
    run,
    show,
    wait_running,
)

ORDER = (
    "test_start.py",
    "test_privileges.py",
    "test_link_unit.py",
    "test_reload.py",
    "test_restart.py",
    "test_watchdog.py",
    "test_flood.py",
    "test_stop.py",
)
_ecu_numbers = itertools.count(1)
EMULATION_DROP_IN = Path("/etc/systemd/system/roadest-can.service.d/emulated-guest.conf")
#: Under qemu TCG (no KVM) Python runs 13-50x slower than natively and the guest's vCPUs stall
#: for seconds when the host is loaded: the unit's WatchdogSec=2s and TimeoutStartSec=30s are
#: for a real gateway. The mechanism under test is the same; the tests read the values back from
#: systemd (WatchdogUSec) and derive their bounds from them. tests/deploy checks the unit's own.
EMULATION_SETTINGS = """[Service]
WatchdogSec=10s
TimeoutStartSec=180s
"""


def pytest_collection_modifyitems(items: list[pytest.Item]) -> None:
    rank = {name: i for i, name in enumerate(ORDER)}
    items.sort(key=lambda item: rank.get(item.path.name, len(ORDER)))


@pytest.fixture(scope="session")
def installed() -> str:
    """The units and config installed by the wheel's own ``install-systemd``; its output."""
    assert shutil.which("roadest-can") == "/opt/roadest-can/bin/roadest-can", (
        "the project must be the wheel installed in /opt/roadest-can"
    )
    done = run("roadest-can", "install-systemd", "--interface", INTERFACE)
    # The default config was installed; the tests run the HIL config (a 100 Hz loop for TCG).
    install_test_config()
    if run("systemd-detect-virt", check=False).stdout.strip() == "qemu":  # emulated, not KVM
        EMULATION_DROP_IN.parent.mkdir(parents=True, exist_ok=True)
        EMULATION_DROP_IN.write_text(EMULATION_SETTINGS)
    run("systemctl", "daemon-reload")
    return done.stdout


@pytest.fixture
def running(installed: str) -> dict[str, str]:
    """The gateway service active (running); its ``systemctl show`` state."""
    state = show()
    if is_running(state):
        return state
    run("systemctl", "start", "--no-block", UNIT)
    return wait_running(timeout_s=START_WAIT_S)


@pytest.fixture
def ecu(installed: str) -> Iterator[Callable[..., str]]:
    """``ecu(*args)``: the virtual ECU playing onto vcan0 as a transient unit; its unit name."""
    units: list[str] = []

    def start(*args: str) -> str:
        unit = f"roadest-ecu-{next(_ecu_numbers)}.service"
        argv = ["roadest-can", "ecu", "--bus", f"socketcan:{INTERFACE}", "--max-late", "0.05"]
        run(
            "systemd-run", "--unit", unit, "--no-block",
            # kept after it exits, so that its result can be read
            "--property=RemainAfterExit=yes", "--property=Environment=OPENBLAS_NUM_THREADS=1",
            "/opt/roadest-can/bin/" + argv[0], *argv[1:], *args,
        )  # fmt: skip
        units.append(unit)
        return unit

    yield start
    for unit in units:
        run("systemctl", "stop", unit, check=False)
        run("systemctl", "reset-failed", unit, check=False)
