"""systemctl reload: a valid changed config is applied; a broken one is rejected, service up."""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path

import pytest
from systemd_helpers import (
    CONFIG,
    TEST_CONFIG,
    UNIT,
    first,
    install_test_config,
    journal,
    monotonic_s,
    run,
    show,
    wait_for,
)

pytestmark = pytest.mark.systemd

#: a state file path the reloaded config names (under StateDirectory=, which the unit may write)
RELOADED_STATE = Path("/var/lib/roadest-can/theta-after-reload.json")


@pytest.fixture
def restore_config(running) -> Iterator[None]:
    """The tests' config back in place (and reloaded) after the test."""
    yield
    install_test_config()
    since = monotonic_s()
    run("systemctl", "reload", UNIT)
    wait_for("the config restored", lambda: first(journal(since_s=since), "config reloaded"))


def _reload(text: str) -> float:
    install_test_config(text)
    since = monotonic_s()
    run("systemctl", "reload", UNIT)
    return since


def test_a_valid_changed_config_is_applied(running, restore_config):
    text = TEST_CONFIG.read_text()
    assert "\n  file: null" in text  # state.file
    RELOADED_STATE.unlink(missing_ok=True)
    since = _reload(text.replace("\n  file: null", f"\n  file: {RELOADED_STATE}", 1))
    entry = wait_for(
        "the reload in the journal", lambda: first(journal(since_s=since), "config reloaded from")
    )
    assert entry.message.endswith(f"config reloaded from {CONFIG}"), entry.message
    assert entry.pid == int(running["MainPID"])
    # Applied: the loop saves theta (every state.save_interval_s) to the file the new config names.
    wait_for(f"{RELOADED_STATE} written by the reloaded daemon", RELOADED_STATE.exists)
    state = show()
    assert (state["ActiveState"], state["SubState"]) == ("active", "running")
    assert state["MainPID"] == running["MainPID"] and state["NRestarts"] == running["NRestarts"]


def test_a_broken_config_is_rejected_and_the_service_stays_active(running, restore_config):
    text = TEST_CONFIG.read_text()
    assert "\n  rate_hz: 100\n" in text
    since = _reload(text.replace("\n  rate_hz: 100\n", "\n  rate_hz: 0\n", 1))
    entry = wait_for(
        "the rejection in the journal",
        lambda: first(journal(since_s=since), "config reload rejected"),
    )
    # The file, the key and the problem.
    expected = f"{CONFIG}: loop.rate_hz: must be within 1..10000 Hz"
    assert expected in entry.message, entry.message
    state = show()
    assert (state["ActiveState"], state["SubState"]) == ("active", "running")
    assert state["MainPID"] == running["MainPID"] and state["NRestarts"] == running["NRestarts"]
    assert not first(journal(since_s=since), "config reloaded from")
