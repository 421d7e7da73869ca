"""The units as installed pass ``systemd-analyze verify`` and ``security`` (exposure <= 2.0)."""

from __future__ import annotations

import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from roadest_can import resources
from roadest_can.systemd.install import UNIT_FILES, InstallPlan, install

SYSTEMD_ANALYZE = shutil.which("systemd-analyze")
MAX_EXPOSURE = 2.0

pytestmark = pytest.mark.skipif(
    SYSTEMD_ANALYZE is None and not os.environ.get("CI"),
    reason="systemd-analyze not installed (Debian package systemd; `make test` installs it)",
)


@pytest.fixture
def unit_dir(tmp_path: Path) -> Path:
    """The units installed as on a vehicle, running this venv's roadest-can (verify needs it)."""
    executable = Path(sys.executable).parent / "roadest-can"
    assert executable.is_file(), "the package is not installed in this venv"
    config = tmp_path / "gateway.yaml"
    config.write_text("# placeholder config for the install step\n")
    plan = InstallPlan(tmp_path / "root", str(executable), "can0", config)
    install(plan)
    return plan.unit_dir


def _analyze(*args: str) -> subprocess.CompletedProcess[str]:
    assert SYSTEMD_ANALYZE is not None, "CI must have systemd-analyze (apt-get install systemd)"
    return subprocess.run(
        [SYSTEMD_ANALYZE, *args], capture_output=True, text=True, timeout=120, check=False
    )


# systemd-analyze takes the template through an instance name next to it.
UNITS_TO_CHECK = ["roadest-can.service", "roadest-can-link@can0.service"]


@pytest.mark.parametrize("unit", UNITS_TO_CHECK)
def test_verify_is_clean(unit_dir, unit):
    result = _analyze("verify", "--man=no", str(unit_dir / unit))
    assert result.returncode == 0, result.stderr
    assert result.stdout + result.stderr == ""


def test_verify_would_catch_a_broken_unit(unit_dir):
    """The check is real: a typo in a dependency or a key is reported."""
    gateway = unit_dir / "roadest-can.service"
    text = gateway.read_text()
    gateway.write_text(text.replace("BindsTo=roadest-can-link@", "BindsTo=roadest-can-lnk@"))
    assert _analyze("verify", "--man=no", str(gateway)).returncode != 0
    gateway.write_text(text.replace("[Service]\n", "[Service]\nWatchdogSecs=2s\n"))
    assert "Unknown key" in _analyze("verify", "--man=no", str(gateway)).stderr


@pytest.mark.parametrize("unit", UNITS_TO_CHECK)
def test_security_exposure_is_at_most_2(unit_dir, unit):
    result = _analyze("security", "--offline=yes", str(unit_dir / unit))
    assert result.returncode == 0, result.stderr
    match = re.search(r"Overall exposure level for \S+: (\d+\.\d+)", result.stdout)
    assert match, result.stdout
    assert float(match.group(1)) <= MAX_EXPOSURE, result.stdout


def test_every_command_of_the_units_exists(unit_dir):
    """verify (systemd 252) checks only the first command of each Exec* setting; check all."""
    for name in UNIT_FILES:
        for line in (unit_dir / name).read_text().splitlines():
            key, _, value = line.partition("=")
            if key.startswith("Exec"):
                program = value.lstrip("-@:+!").split()[0]
                assert os.access(program, os.X_OK), f"{name}: {line}"


def test_gateway_unit_is_a_watchdogged_notify_service():
    text = resources.config_path("systemd/roadest-can.service").read_text()
    settings = dict(
        line.split("=", 1) for line in text.splitlines() if "=" in line and line[0] != "#"
    )
    assert settings["Type"] == "notify" and settings["NotifyAccess"] == "main"
    assert settings["Restart"] == "on-failure"
    assert int(settings["StartLimitBurst"]) >= 1 and settings["StartLimitIntervalSec"]
    assert settings["WatchdogSec"] == "2s"
    assert settings["DynamicUser"] == "yes" and settings["CapabilityBoundingSet"] == ""
    assert settings["RestrictAddressFamilies"].split() == ["AF_CAN", "AF_UNIX", "AF_NETLINK"]
    assert settings["StateDirectory"] == "roadest-can"
