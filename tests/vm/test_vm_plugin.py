"""The pytest harness end to end on a throw-away project, without booting (a boot is the vcan run).

Each case runs a real ``python -m pytest`` with the plugin loaded, then checks what it reported.
"""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

from roadest_vm import pytest_plugin
from roadest_vm.vcan import native_vcan_problem

CONFTEST = 'pytest_plugins = ["roadest_vm.pytest_plugin"]\n'
TOOLS = Path(__file__).resolve().parents[2] / "tools"
TESTS = """
import pytest

def test_plain():
    pass

@pytest.mark.vcan
def test_needs_vcan():
    pass
"""
INI = "[pytest]\naddopts = --strict-markers -rA\nmarkers =\n    vcan: needs vcan0\n"


def run_pytest(tmp_path, *args: str, **env: str) -> subprocess.CompletedProcess[str]:
    (tmp_path / "conftest.py").write_text(CONFTEST)
    (tmp_path / "test_sample.py").write_text(TESTS)
    (tmp_path / "pytest.ini").write_text(INI)
    environ = {k: v for k, v in os.environ.items() if not k.startswith("ROADEST_")}
    environ["PYTHONPATH"] = str(TOOLS)  # the harness is not installed: tooling, not product
    environ.update(env)
    return subprocess.run(
        [sys.executable, "-m", "pytest", "-p", "no:cacheprovider", *args],
        cwd=tmp_path, env=environ, capture_output=True, text=True, timeout=120, check=False,
    )  # fmt: skip


def test_deselecting_vcan_runs_no_vm(tmp_path):
    done = run_pytest(tmp_path, "-m", "not vcan", ROADEST_VCAN="vm", PATH="/nonexistent")
    assert done.returncode == 0, done.stdout
    assert "1 passed, 1 deselected" in done.stdout and "VM" not in done.stdout


def test_a_vm_that_cannot_be_prepared_fails_the_vcan_tests_with_the_reason(tmp_path):
    # no apt-cache on PATH: the kernel cannot be resolved, so the VM cannot be built
    done = run_pytest(
        tmp_path, ROADEST_VCAN="vm", PATH="/nonexistent", ROADEST_VM_CACHE=str(tmp_path / "c")
    )
    assert done.returncode == 1, done.stdout
    assert "FAILED test_sample.py::test_needs_vcan" in done.stdout
    assert "PASSED test_sample.py::test_plain" in done.stdout
    assert "the VM failed: cannot run apt-cache" in done.stdout
    assert "skipped" not in done.stdout


@pytest.mark.skipif(native_vcan_problem() is None, reason="this host has a native vcan0")
def test_forced_native_without_vcan0_fails_with_the_reason(tmp_path):
    done = run_pytest(tmp_path, ROADEST_VCAN="native")
    assert done.returncode == 1, done.stdout
    assert "vcan test cannot run: ROADEST_VCAN=native, but no network interface vcan0" in (
        done.stdout
    )


def test_inside_the_vm_the_harness_does_not_recurse(tmp_path):
    # ROADEST_IN_VM=1 with ROADEST_VCAN=vm: the inner run takes the native route, never a VM
    done = run_pytest(tmp_path, ROADEST_IN_VM="1", ROADEST_VCAN="vm", PATH="/nonexistent")
    if native_vcan_problem() is None:
        assert done.returncode == 0, done.stdout
    else:
        assert done.returncode == 1, done.stdout
        assert "vcan test cannot run: inside the VM, but no network interface vcan0" in (
            done.stdout
        )
    assert "apt-cache" not in done.stdout


def test_an_unknown_route_is_a_usage_error(tmp_path):
    done = run_pytest(tmp_path, ROADEST_VCAN="sometimes")
    assert done.returncode == 4
    assert "ROADEST_VCAN='sometimes': expected auto, native or vm" in done.stderr


def test_ci_accepts_only_a_not_real_time_skip_from_inside_the_vm():
    ci, local = {"CI": "true"}, {}
    assert not pytest_plugin.skip_allowed("no vcan0 here", ci)
    assert pytest_plugin.skip_allowed(f"{pytest_plugin.NOT_REAL_TIME} 41 % of frames", ci)
    assert pytest_plugin.skip_allowed("no vcan0 here", local)
