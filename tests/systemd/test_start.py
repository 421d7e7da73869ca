"""Install from the wheel, enable --now: active only after READY=1; the virtual ECU drives it."""

from __future__ import annotations

import pytest
from systemd_helpers import (
    INTERFACE,
    LINK_UNIT,
    START_WAIT_S,
    STATE_FILE,
    UNIT,
    UNIT_FILE,
    candump,
    journal,
    monotonic_s,
    run,
    show,
    stats_field,
    wait_for,
    wait_unit_finished,
)

pytestmark = pytest.mark.systemd

#: RoadEstimate, BO_ 768 (0x300) in dbc/roadest.dbc; candump filter id:mask
ROAD_ESTIMATE_FILTER = f"{INTERFACE},300:7FF"


def test_install_systemd_writes_the_units_for_vcan0(installed):
    assert f"{UNIT_FILE}" in installed
    text = UNIT_FILE.read_text()
    exec_start = (
        "ExecStart=/opt/roadest-can/bin/roadest-can gateway "
        f"--config /etc/roadest-can/gateway.yaml --bus socketcan:{INTERFACE}\n"
    )
    assert exec_start in text
    assert f"BindsTo={LINK_UNIT}\n" in text
    assert show(UNIT, ("LoadState",))["LoadState"] == "loaded"


def test_enable_now_is_active_only_after_ready_with_the_daemons_status(installed):
    """Type=notify: systemd keeps the unit activating, its process alive, until READY=1."""
    run("systemctl", "stop", UNIT)
    STATE_FILE.unlink(missing_ok=True)  # a first start: nothing to restore
    since = monotonic_s()
    run("systemctl", "enable", "--now", "--no-block", UNIT)
    seen: list[tuple[str, str, str]] = []

    def active() -> dict[str, str] | None:
        state = show()
        seen.append((state["ActiveState"], state["SubState"], state["MainPID"]))
        return state if state["ActiveState"] in ("active", "failed") else None

    state = wait_for("the service left activating", active, START_WAIT_S)
    assert (state["ActiveState"], state["SubState"]) == ("active", "running"), seen
    waiting = [s for s in seen if s[:2] == ("activating", "start") and s[2] != "0"]
    assert waiting, f"never seen activating with its process running: {seen}"
    assert run("systemctl", "is-enabled", UNIT).stdout.strip() == "enabled"
    status = state["StatusText"]
    assert status == f"running on socketcan:{INTERFACE}" or status.startswith("status="), status
    pid = int(state["MainPID"])
    messages = [e.message for e in journal(since_s=since) if e.pid == pid]
    assert any(f"gateway running on socketcan:{INTERFACE}" in m for m in messages), messages
    assert not any("restored theta" in m for m in messages), messages


def test_the_virtual_ecu_drives_it_and_road_estimates_appear_on_vcan0(running, ecu):
    unit = ecu("--scenario", "paper_100hz")
    frames = candump(ROAD_ESTIMATE_FILTER, 50)
    assert len(frames) == 50, frames
    assert all(f" {INTERFACE} 300#" in line for line in frames), frames[:3]
    ecu_state = wait_unit_finished(unit, START_WAIT_S)
    assert ecu_state["Result"] == "success", ecu_state

    def accepted() -> int | None:  # the daemon's STATUS= stats line, every stats_interval_s
        value = stats_field(show()["StatusText"], "accepted")
        return int(value) if value and int(value) > 0 else None

    assert wait_for("frames accepted in the daemon's StatusText", accepted) > 0
    assert show()["MainPID"] == running["MainPID"]
