"""Bad arguments of ``roadest-can fleet``: one line on stderr, exit status 2, before Dask starts."""

from __future__ import annotations

import subprocess
import sys

import pytest
from fleet_helpers import ROOT


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["{tmp}/missing*.log"], "{tmp}/missing*.log: logs: no such file, directory or matching"),
        (["{tmp}", "--config", "{tmp}/none.yaml"], "{tmp}/none.yaml: file: No such file"),
        (["{tmp}/a.log", "--workers", "0"], "--workers: 0: must be at least 1"),
    ],
)
def test_bad_arguments_are_one_line_and_status_2(tmp_path, args, message):
    (tmp_path / "a.log").write_text("(1.000000) can0 100#00\n")
    argv = [a.format(tmp=tmp_path) for a in args]
    done = subprocess.run(
        [sys.executable, "-m", "roadest_can", "fleet", *argv, "--out", str(tmp_path / "out")],
        cwd=ROOT, capture_output=True, text=True, check=False, timeout=120,
    )  # fmt: skip
    assert done.returncode == 2
    (line,) = done.stderr.strip().splitlines()
    assert line.startswith(f"roadest-can fleet: error: {message.format(tmp=tmp_path)}"), line
