"""Dask and the table stack are the [fleet] extra: the daemon never imports them."""

from __future__ import annotations

import subprocess
import sys

from fleet_helpers import ROOT

HEAVY = ("dask", "distributed", "pandas", "pyarrow", "tqdm", "bokeh", "asammdf")


def loaded_after(code: str) -> list[str]:
    probe = f"{code}\nimport sys\nprint(sorted({{m.split('.')[0] for m in sys.modules}}))"
    done = subprocess.run([sys.executable, "-c", probe], cwd=ROOT, capture_output=True,
                          text=True, check=True)  # fmt: skip
    modules = eval(done.stdout.strip().splitlines()[-1])
    return [m for m in HEAVY if m in modules]


def test_the_daemon_does_not_import_the_fleet_extra():
    assert loaded_after("import roadest_can.gateway.daemon") == []
    assert loaded_after("from roadest_can.cli import build_parser; build_parser('gateway')") == []


def test_the_command_line_lists_fleet_without_importing_it():
    assert loaded_after("from roadest_can.cli import build_parser; build_parser()") == []
    done = subprocess.run([sys.executable, "-m", "roadest_can", "fleet", "--help"], cwd=ROOT,
                          capture_output=True, text=True, check=True)  # fmt: skip
    for option in ("--scheduler", "--workers", "--config", "--vehicle", "--signal-map"):
        assert option in done.stdout  # replay's own options, through one place
