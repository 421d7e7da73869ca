"""The link unit on vcan: active, nothing failed, and it says which settings it skipped."""

from __future__ import annotations

from pathlib import Path

import pytest
from systemd_helpers import INTERFACE, LINK_UNIT, journal, show

pytestmark = pytest.mark.systemd

IFF_UP = 0x1


def test_the_link_unit_is_active_on_vcan0_and_says_what_it_skipped(running):
    device = show(f"sys-subsystem-net-devices-{INTERFACE}.device", ("ActiveState",))
    assert device["ActiveState"] == "active", device  # udev saw the interface: BindsTo holds
    state = show(LINK_UNIT, ("ActiveState", "SubState", "Result", "ExecMainStatus"))
    assert state == {
        "ActiveState": "active", "SubState": "exited", "Result": "success", "ExecMainStatus": "0"
    }  # fmt: skip
    messages = [e.message for e in journal(LINK_UNIT)]
    skipped = (
        f"{INTERFACE} is a virtual CAN interface (vcan): bitrate 500000 and restart-ms 100 "
        "do not apply, skipped"
    )
    assert skipped in messages, messages
    assert not any("fail" in m.lower() for m in messages), messages
    flags = int((Path("/sys/class/net") / INTERFACE / "flags").read_text(), 16)
    assert flags & IFF_UP, f"{INTERFACE} was left down"
