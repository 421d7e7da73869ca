"""The suite's own guard (tests/conftest.py): a test that leaves a bus or a thread behind fails."""

from __future__ import annotations

from pathlib import Path

import pytest

pytest_plugins = ["pytester"]

LEAKY_TESTS = """
import threading, time
import can

def test_leaves_a_bus_open():
    can.Bus(interface="virtual", channel="leak")

def test_leaves_a_thread_running():
    threading.Thread(target=time.sleep, args=(30,), daemon=True).start()

def test_cleans_up():
    with can.Bus(interface="virtual", channel="ok"):
        pass
"""


def test_leaked_buses_and_threads_fail_the_test(
    pytester: pytest.Pytester, monkeypatch: pytest.MonkeyPatch
) -> None:
    # the root conftest loads the VM harness's plugin, which is tooling in tools/, not installed
    monkeypatch.setenv("PYTHONPATH", str(Path(__file__).resolve().parents[1] / "tools"))
    pytester.makeconftest((Path(__file__).parent / "conftest.py").read_text())
    pytester.makepyfile(test_leaky=LEAKY_TESTS)
    result = pytester.runpytest_subprocess("-p", "no:cacheprovider")
    result.assert_outcomes(passed=3, errors=2)
    result.stdout.fnmatch_lines(
        [
            "*buses not shut down: ?'Virtual bus channel leak'?*",
            "*threads still running: ?'Thread-* (sleep)'?*",
        ]
    )
