"""theta survives a restart through the state file under StateDirectory=; kill -9 restarts it."""

from __future__ import annotations

import json
import os
import signal

import pytest
from systemd_helpers import (
    START_WAIT_S,
    STATE_FILE,
    UNIT,
    first,
    journal,
    monotonic_s,
    run,
    wait_running,
    wait_unit_finished,
)

pytestmark = pytest.mark.systemd


def test_theta_survives_a_restart_and_the_journal_says_so(running, ecu):
    wait_unit_finished(ecu("--scenario", "paper_100hz"), START_WAIT_S)  # theta estimated
    run("systemctl", "stop", UNIT)  # saves the last state
    saved = json.loads(STATE_FILE.read_text())["estimator"]["theta"]
    since = monotonic_s()
    run("systemctl", "start", "--no-block", UNIT)
    state = wait_running(timeout_s=START_WAIT_S)
    entries = [e for e in journal(since_s=since) if e.invocation == state["InvocationID"]]
    restored = first(entries, "restored theta=")
    assert restored is not None, [e.message for e in entries]
    assert restored.message.endswith(f"restored theta={saved:.3f} from {STATE_FILE}")


def test_kill_9_restarts_it(running):
    before = running
    since = monotonic_s()
    os.kill(int(before["MainPID"]), signal.SIGKILL)
    after = wait_running(previous_pid=before["MainPID"])
    assert int(after["NRestarts"]) == int(before["NRestarts"]) + 1
    exited = first(journal(since_s=since), "Main process exited")
    assert exited is not None and "status=9/KILL" in exited.message, exited
