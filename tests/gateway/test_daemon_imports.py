"""The daemon's runtime is the product only: it never imports the experiments, the virtual ECUs,
the fleet, the tooling or their extras (scipy, matplotlib)."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
NOT_THE_DAEMONS = (
    "roadest_can.experiments",
    "roadest_can.ecu",
    "roadest_can.carsim",
    "roadest_can.fleet",
    "roadest_can.demo",
    "roadest_vm",
    "scipy",
    "matplotlib",
)


def test_the_gateway_command_imports_none_of_the_rest() -> None:
    probe = (
        "import sys\n"
        "from roadest_can.cli import build_parser\n"
        "build_parser('gateway')\n"
        "import roadest_can.gateway.daemon\n"
        "from roadest_can.gateway.assembly import build_core\n"
        "from roadest_can.gateway.config import load_gateway_config\n"
        "build_core(load_gateway_config())\n"
        "print(' '.join(sorted(sys.modules)))\n"
    )
    done = subprocess.run(
        [sys.executable, "-c", probe], cwd=ROOT, capture_output=True, text=True, check=True
    )
    loaded = done.stdout.split()
    assert "roadest_can.gateway.core" in loaded  # the probe did import the daemon's modules
    imported = [m for m in loaded if m.startswith(NOT_THE_DAEMONS)]
    assert imported == []
