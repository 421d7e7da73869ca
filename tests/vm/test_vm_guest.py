"""The guest scripts: PID 1 parses as POSIX sh; the command script sets exactly cwd, env, argv."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

from roadest_vm import guest


@pytest.mark.parametrize("shell", ["/bin/sh", "/bin/busybox"])
def test_init_script_parses(shell, tmp_path):  # busybox-static: installed by `make sysdeps`
    init = tmp_path / "init"
    init.write_text(guest.INIT_SCRIPT)
    argv = [shell, "-n", str(init)] if shell == "/bin/sh" else [shell, "sh", "-n", str(init)]
    done = subprocess.run(argv, capture_output=True, text=True, check=False)
    assert done.returncode == 0, done.stderr


def test_init_script_brings_up_both_vcans_as_can_fd():
    assert "ip link set $dev mtu 72" in guest.INIT_SCRIPT
    assert "for dev in vcan0 vcan1; do" in guest.INIT_SCRIPT


def test_command_script_runs_argv_in_cwd_with_exactly_env(tmp_path):
    # LC_ALL is set, so Python does not coerce the C locale by adding LC_CTYPE to its environ
    env = {"ODD": 'it\'s $HOME `x` "q"', "PATH": "/usr/bin:/bin", "EMPTY": "", "LC_ALL": "C"}
    argv = [
        sys.executable,
        "-c",
        "import json, os, sys; print(json.dumps([os.getcwd(), dict(os.environ), sys.argv[1:]]))",
        "two words",
        "*",
    ]
    script = tmp_path / "cmd.sh"
    script.write_text(guest.command_script(argv, env, str(tmp_path)))
    done = subprocess.run(["/bin/sh", str(script)], capture_output=True, text=True, check=True)
    cwd, seen_env, args = json.loads(done.stdout)
    assert Path(cwd) == tmp_path
    assert seen_env == env
    assert args == ["two words", "*"]


def test_command_script_reports_a_missing_directory(tmp_path):
    script = tmp_path / "cmd.sh"
    script.write_text(guest.command_script(["true"], {}, str(tmp_path / "gone")))
    assert subprocess.run(["/bin/sh", str(script)], capture_output=True).returncode == 125
