"""systemctl stop: the daemon ends within 1 s, exit status 0, with the last state saved."""

from __future__ import annotations

import json
import time

import pytest
from systemd_helpers import STATE_FILE, UNIT, run, show

pytestmark = pytest.mark.systemd

#: s, the rule of the issue: SIGTERM ends the loop within one tick and the shutdown is bounded
MAX_STOP_S = 1.0
TIMESTAMPS = (
    "ActiveState",
    "Result",
    "ExecMainCode",
    "ExecMainStatus",
    "ActiveExitTimestampMonotonic",
    "InactiveEnterTimestampMonotonic",
)


def test_stop_takes_at_most_1_s_exits_0_and_saves_the_state(running):
    requested_wall_s = time.time()
    run("systemctl", "stop", UNIT)
    state = show(UNIT, TIMESTAMPS)
    assert (state["ActiveState"], state["Result"]) == ("inactive", "success"), state
    assert (state["ExecMainCode"], state["ExecMainStatus"]) == ("1", "0"), state  # CLD_EXITED, 0
    # systemd's own times: from leaving active (SIGTERM sent) to inactive (the process gone)
    stop_s = (
        int(state["InactiveEnterTimestampMonotonic"]) - int(state["ActiveExitTimestampMonotonic"])
    ) / 1e6
    assert 0 < stop_s <= MAX_STOP_S, stop_s
    saved = json.loads(STATE_FILE.read_text())
    assert saved["saved_at_s"] >= requested_wall_s, (saved["saved_at_s"], requested_wall_s)
