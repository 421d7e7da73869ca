"""A dynamic, unprivileged user without capabilities, which still has its CAN socket."""

from __future__ import annotations

import re

import pytest
from systemd_helpers import UNIT, UNIT_FILE, proc_status, run, show, stats_field, wait_for

pytestmark = pytest.mark.systemd

#: systemd.exec(5), DynamicUser=: UIDs and GIDs are allocated from 61184-65519
DYNAMIC_UIDS = range(61184, 65520)
NO_CAPABILITIES = "0000000000000000"
EXPOSURE_RE = re.compile(r"Overall exposure level for \S+: (\d+\.\d+)")
#: the project's bound (tests/deploy/test_systemd_units.py)
MAX_EXPOSURE = 2.0


def test_the_daemon_is_a_dynamic_user_without_capabilities(running):
    uid = int(running["UID"])
    assert uid in DYNAMIC_UIDS, running
    status = proc_status(int(running["MainPID"]))
    assert status["Uid"].split() == [str(uid)] * 4, status["Uid"]
    for key in ("CapInh", "CapPrm", "CapEff", "CapBnd", "CapAmb"):
        assert status[key] == NO_CAPABILITIES, (key, status[key])
    assert status["NoNewPrivs"] == "1"


def test_and_still_opens_its_can_socket(running):
    """bus=up and frames sent (tx) in the daemon's STATUS=: its AF_CAN socket is open and works."""

    def sending() -> str | None:
        text = show()["StatusText"]
        tx = stats_field(text, "tx")
        return text if stats_field(text, "bus") == "up" and tx and int(tx) > 0 else None

    text = wait_for("bus=up and tx > 0 in StatusText", sending)
    assert stats_field(text, "tx_errors") == "0", text


def test_security_exposure_online_is_the_offline_one(running):
    online = run("systemd-analyze", "security", "--no-pager", UNIT).stdout
    offline = run("systemd-analyze", "security", "--no-pager", "--offline=yes", str(UNIT_FILE))
    online_match = EXPOSURE_RE.search(online)
    offline_match = EXPOSURE_RE.search(offline.stdout)
    assert online_match and offline_match, (online, offline.stdout)
    assert online_match.group(1) == offline_match.group(1), (online, offline.stdout)
    assert float(online_match.group(1)) <= MAX_EXPOSURE
