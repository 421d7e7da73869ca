"""A frozen loop (SIGSTOP) stops feeding the watchdog: systemd kills and restarts the daemon."""

from __future__ import annotations

import os
import signal

import pytest
from systemd_helpers import first, journal, monotonic_s, timespan_s, wait_running

pytestmark = pytest.mark.systemd

#: s. The rule: the loop sends WATCHDOG=1 every WatchdogSec/2, so when it freezes at t the last
#: keep-alive is from before t and systemd's watchdog fires by t + WatchdogSec. The margin is
#: systemd's own latency in acting on its timer and logging it in the emulated guest.
MARGIN_S = 2.0


def test_sigstop_is_caught_by_the_watchdog_and_the_service_restarted(running):
    before = running
    watchdog_s = timespan_s(before["WatchdogUSec"])
    assert watchdog_s > 0, before
    pid = int(before["MainPID"])
    earlier = [e for e in journal() if e.invocation == before["InvocationID"]]
    assert not first(earlier, "Watchdog timeout"), "the unfrozen loop must keep the watchdog fed"
    frozen_at = monotonic_s()
    os.kill(pid, signal.SIGSTOP)
    after = wait_running(previous_pid=before["MainPID"])
    entries = journal(since_s=frozen_at)
    timeout = first(entries, "Watchdog timeout")
    assert timeout is not None and timeout.pid == 1, [e.message for e in entries]
    assert f"(limit {watchdog_s:g}s)" in timeout.message, timeout.message
    assert 0 <= timeout.monotonic_s - frozen_at <= watchdog_s + MARGIN_S, (
        timeout.monotonic_s - frozen_at
    )
    # WatchdogSignal= defaults to SIGABRT; Restart=on-failure brings it back.
    assert first(entries, "status=6/ABRT") is not None, [e.message for e in entries]
    assert int(after["NRestarts"]) == int(before["NRestarts"]) + 1
