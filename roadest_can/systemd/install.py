"""Install the systemd units and a default gateway config under a root directory (``/`` or a stage).

The units come from ``configs/systemd/`` with two values rewritten for this machine: the path of the
``roadest-can`` executable (``/usr/bin/roadest-can`` in the files) and the CAN interface
(``can0``). An existing config is never overwritten; uninstall removes it only while it is still the
untouched default (or with ``purge``). The theta state under ``/var/lib`` is left alone.
"""

from __future__ import annotations

import logging
import re
import shutil
import sys
from dataclasses import dataclass
from pathlib import Path

from roadest_can import resources
from roadest_can.errors import ConfigError

log = logging.getLogger(__name__)

GATEWAY_UNIT = "roadest-can.service"
LINK_UNIT_TEMPLATE = "roadest-can-link@.service"
UNIT_FILES = (GATEWAY_UNIT, LINK_UNIT_TEMPLATE)
UNIT_DIR = Path("etc/systemd/system")
CONFIG_DIR = Path("etc/roadest-can")
CONFIG_NAME = "gateway.yaml"
#: the values the unit files are written with
UNIT_EXECUTABLE = "/usr/bin/roadest-can"
UNIT_INTERFACE = "can0"
_INTERFACE_RE = re.compile(r"[A-Za-z0-9_.-]{1,15}")  # a Linux interface name (IFNAMSIZ 16)


@dataclass(frozen=True)
class InstallPlan:
    #: directory standing for "/" ("/" itself on the target machine)
    root: Path
    #: absolute path of roadest-can on the target machine
    executable: str
    #: CAN interface the gateway uses and the link unit brings up
    interface: str
    #: the default config copied to etc/roadest-can/gateway.yaml
    config_source: Path

    def __post_init__(self) -> None:
        if not _INTERFACE_RE.fullmatch(self.interface):
            raise ConfigError(
                "command line", "--interface", f"{self.interface!r} is no interface name"
            )
        if not self.executable.startswith("/") or any(c.isspace() for c in self.executable):
            raise ConfigError(
                "command line",
                "--executable",
                f"{self.executable!r}: need an absolute path, no spaces",
            )

    @property
    def unit_dir(self) -> Path:
        return self.root / UNIT_DIR

    @property
    def config_file(self) -> Path:
        return self.root / CONFIG_DIR / CONFIG_NAME


def default_executable() -> str:
    """The ``roadest-can`` script of the running installation (a venv's, else the one on PATH)."""
    beside_python = Path(sys.executable).parent / "roadest-can"
    if beside_python.is_file():
        return str(beside_python.absolute())
    return shutil.which("roadest-can") or UNIT_EXECUTABLE


def unit_source(name: str) -> Path:
    return resources.config_path(f"systemd/{name}")


def render_unit(text: str, executable: str, interface: str) -> str:
    """The unit text with the executable path and the CAN interface of this machine."""
    text = text.replace(UNIT_EXECUTABLE, executable)
    # Only the interface references: "@can0.service" and "socketcan:can0" (not e.g. "can0x").
    return re.sub(rf"(?<=[@:]){re.escape(UNIT_INTERFACE)}\b", interface, text)


def install(plan: InstallPlan) -> list[str]:
    """Write the units (replacing older copies) and the config (only if absent); what was done."""
    done: list[str] = []
    if plan.executable.startswith(("/root/", "/home/")):
        log.warning(
            "%s is under /root or /home, which ProtectHome=yes hides from the service; "
            "install roadest-can system-wide (for example a venv in /opt) before starting it",
            plan.executable,
        )
    plan.unit_dir.mkdir(parents=True, exist_ok=True)
    for name in UNIT_FILES:
        text = render_unit(
            unit_source(name).read_text(encoding="utf-8"), plan.executable, plan.interface
        )
        target = plan.unit_dir / name
        if target.exists() and target.read_text(encoding="utf-8") == text:
            done.append(f"unchanged {target}")
            continue
        verb = "updated" if target.exists() else "installed"
        target.write_text(text, encoding="utf-8")
        target.chmod(0o644)
        done.append(f"{verb} {target}")
    config = plan.config_file
    if config.exists():
        done.append(f"kept existing {config}")
    else:
        config.parent.mkdir(parents=True, exist_ok=True)
        shutil.copyfile(plan.config_source, config)
        config.chmod(0o644)  # read by the service's dynamic user
        done.append(f"installed {config}")
    return done


def uninstall(plan: InstallPlan, purge: bool = False) -> list[str]:
    """Remove the units; the config only if it is the untouched default, or with ``purge``."""
    done: list[str] = []
    for name in UNIT_FILES:
        target = plan.unit_dir / name
        if target.exists():
            target.unlink()
            done.append(f"removed {target}")
    config = plan.config_file
    if config.exists():
        pristine = (
            plan.config_source.is_file() and config.read_bytes() == plan.config_source.read_bytes()
        )
        if pristine or purge:
            config.unlink()
            done.append(f"removed {config}")
        else:
            done.append(f"kept {config} (changed locally; --purge removes it)")
    if config.parent.is_dir() and not any(config.parent.iterdir()):
        config.parent.rmdir()
        done.append(f"removed {config.parent}")
    return done
