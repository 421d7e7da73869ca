"""A flood of bad frames (cangen, wrong DLC, full rate): counted, and the journal stays bounded."""

from __future__ import annotations

import pytest
from systemd_helpers import (
    INTERFACE,
    journal,
    monotonic_s,
    run,
    show,
    stats_field,
    wait_for,
)

pytestmark = pytest.mark.systemd

FLOOD_S = 20
#: WheelSpeed, BO_ 256 (0x100) with DLC 5 in dbc/roadest.dbc; sent with 3 bytes
WHEEL_SPEED_ID = "100"
WRONG_DLC = "3"
#: The rule (protocol/ratelimit.py, used by the gate): a rejection reason is logged at most once
#: per second of frame time, the next line counting the suppressed ones; the stats line comes
#: every loop.stats_interval_s (2 s in configs/hil/gateway_100hz.yaml). One reason here, so at
#: most 60 + 30 lines a minute; 10 more for anything else the daemon may say once.
MAX_LINES_PER_MINUTE = 60 + 30 + 10


def _rejected_wrong_dlc(status_text: str) -> int:
    rejected = stats_field(status_text, "rejected") or ""
    counts = dict(item.split("=", 1) for item in rejected.split(",") if "=" in item)
    return int(counts.get("wrong_dlc", 0))


def test_a_flood_of_bad_frames_is_counted_and_logged_rate_limited(running):
    pid = int(running["MainPID"])
    before = _rejected_wrong_dlc(running["StatusText"])
    start = monotonic_s()
    # -g 0: no gap (full rate); -p 10: wait for the socket instead of failing on ENOBUFS
    cangen = ["cangen", INTERFACE, "-I", WHEEL_SPEED_ID, "-L", WRONG_DLC, "-g", "0", "-p", "10"]
    done = run("timeout", str(FLOOD_S), *cangen, check=False, timeout_s=FLOOD_S + 60)
    assert done.returncode == 124, done  # ended by timeout, not by an error of its own
    end = monotonic_s()
    lines = [e for e in journal(since_s=start) if e.pid == pid and e.monotonic_s <= end]
    minutes = (end - start) / 60
    assert len(lines) <= MAX_LINES_PER_MINUTE * minutes + 5, [e.message for e in lines]

    def counted() -> int | None:  # the next stats STATUS= after the flood
        n = _rejected_wrong_dlc(show()["StatusText"]) - before
        return n if n > 0 else None

    rejected = wait_for("the flood counted in StatusText", counted)
    assert rejected >= 10 * max(len(lines), 1), (rejected, len(lines))
    assert any("wrong_dlc" in e.message and "suppressed" in e.message for e in lines), [
        e.message for e in lines
    ]
    state = show()
    assert (state["ActiveState"], state["MainPID"]) == ("active", str(pid)), state
    # journald did not thin it out itself (its own rate limit would say "Suppressed")
    journald = journal("systemd-journald.service", since_s=start)
    assert not any("Suppressed" in e.message for e in journald), [e.message for e in journald]
