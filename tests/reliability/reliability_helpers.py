"""Helpers of the reliability tests: run the command line as a process and check how it failed."""

from __future__ import annotations

import hashlib
import os
import subprocess
import sys
from collections.abc import Sequence
from pathlib import Path

#: s; every command in these tests must end well within this (a hang fails, it does not block)
TIMEOUT_S = 60.0


def run_cli(args: Sequence[str], cwd: Path, timeout_s: float = TIMEOUT_S,
            env: dict[str, str] | None = None) -> subprocess.CompletedProcess[str]:  # fmt: skip
    """``python -m roadest_can ARGS`` in ``cwd``; raises subprocess.TimeoutExpired on a hang."""
    full_env = dict(os.environ, **(env or {}))
    return subprocess.run(
        [sys.executable, "-m", "roadest_can", *args],
        cwd=cwd, capture_output=True, text=True, timeout=timeout_s, env=full_env,
    )  # fmt: skip


def assert_one_line_error(result: subprocess.CompletedProcess[str], *needles: str) -> str:
    """Exit status 2, exactly one line on stderr (no traceback) containing every needle."""
    lines = result.stderr.splitlines()
    assert result.returncode == 2, (result.returncode, result.stderr[-2000:])
    assert "Traceback" not in result.stderr, result.stderr
    assert len(lines) == 1, result.stderr
    for needle in needles:
        assert needle in lines[0], (needle, lines[0])
    return lines[0]


def digest(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def digests(directory: Path) -> dict[str, str]:
    """sha256 of every file under ``directory`` (names relative to it)."""
    return {
        str(p.relative_to(directory)): digest(p)
        for p in sorted(directory.rglob("*"))
        if p.is_file()
    }
