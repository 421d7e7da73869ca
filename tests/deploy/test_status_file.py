"""The gateway status file and ``roadest-can health``, the container's healthcheck."""

from __future__ import annotations

import json
import time
from pathlib import Path

import pytest

from roadest_can.cli import main
from roadest_can.errors import InvalidInputError
from roadest_can.systemd.status_file import (
    ServiceState,
    ServiceStatus,
    assess,
    read_status,
    status_path,
    write_status,
)


def _status(state: ServiceState = ServiceState.RUNNING, at_s: float = 500.0) -> ServiceStatus:
    return ServiceStatus(state, at_s, 1.7e9, 42, "socketcan:vcan0, estimate valid")


def test_write_then_read_round_trips_and_leaves_no_temporaries(tmp_path):
    path = tmp_path / "run" / "status.json"
    write_status(path, _status())
    write_status(path, _status(at_s=501.0))
    assert read_status(path) == _status(at_s=501.0)
    assert json.loads(path.read_text())["state"] == "running"
    assert [p.name for p in path.parent.iterdir()] == ["status.json"]


@pytest.mark.parametrize(
    ("status", "now_s", "healthy", "reason"),
    [
        (_status(at_s=500.0), 503.0, True, "running, updated 3.0 s ago"),
        (_status(at_s=500.0), 499.5, True, "running, updated 0.0 s ago"),  # clock jitter
        (_status(at_s=500.0), 511.0, False, "11.0 s old"),
        (_status(at_s=500.0), 400.0, False, "in the future"),  # a file from the previous boot
        (_status(ServiceState.STOPPING), 500.0, False, "stopped 0.0 s ago"),
        # a clean stop is the last write: hours later it is still a stop, not a stuck loop
        (_status(ServiceState.STOPPING), 3900.0, False, "stopped 3400.0 s ago"),
        (_status(ServiceState.FAILED), 500.0, False, "state failed"),
        (_status(ServiceState.STARTING), 500.0, False, "state starting"),
    ],
)
def test_assess(status, now_s, healthy, reason):
    ok, text = assess(status, now_s, max_age_s=10.0)
    assert ok is healthy
    assert reason in text


@pytest.mark.parametrize(
    ("content", "problem"),
    [
        (None, "no status file"),
        ("{not json", "unreadable"),
        ("[1, 2]", "not a JSON object"),
        ('{"state": "running"}', "lacks 'updated_monotonic_s'"),
        (
            '{"state": "dancing", "updated_monotonic_s": 1, "updated_wall_s": 1, "pid": 1}',
            "bad value",
        ),
        (
            '{"state": "running", "updated_monotonic_s": "soon", "updated_wall_s": 1, "pid": 1}',
            "bad value",
        ),
    ],
)
def test_read_status_names_the_file_and_the_problem(tmp_path, content, problem):
    path = tmp_path / "status.json"
    if content is not None:
        path.write_text(content)
    with pytest.raises(InvalidInputError) as excinfo:
        read_status(path)
    assert str(path) in str(excinfo.value) and problem in str(excinfo.value)


def test_status_path_prefers_explicit_then_runtime_then_state_directory():
    assert status_path({"ROADEST_CAN_STATUS_FILE": "/x/s.json", "RUNTIME_DIRECTORY": "/r"}) == Path(
        "/x/s.json"
    )
    assert status_path({"RUNTIME_DIRECTORY": "/run/a:/run/b", "STATE_DIRECTORY": "/s"}) == Path(
        "/run/a/status.json"
    )
    assert status_path({"STATE_DIRECTORY": "/var/lib/roadest-can"}) == Path(
        "/var/lib/roadest-can/status.json"
    )
    assert status_path({}) == Path("/run/roadest-can/status.json")


def test_health_command_exit_codes(tmp_path, capsys):
    path = tmp_path / "status.json"
    args = ["health", "--status-file", str(path), "--max-age", "10"]
    assert main(args) == 1  # no file yet
    assert "unhealthy: " in capsys.readouterr().out
    write_status(path, _status(at_s=time.monotonic()))
    assert main(args) == 0
    assert capsys.readouterr().out.startswith("healthy: running")
    write_status(path, _status(at_s=time.monotonic() - 60.0))  # the loop stopped writing
    assert main(args) == 1
    assert "the loop is stuck" in capsys.readouterr().out
    write_status(path, _status(ServiceState.FAILED, at_s=time.monotonic()))
    assert main(args) == 1


def test_health_command_finds_the_file_through_the_environment(tmp_path, monkeypatch, capsys):
    monkeypatch.delenv("ROADEST_CAN_STATUS_FILE", raising=False)
    monkeypatch.delenv("RUNTIME_DIRECTORY", raising=False)
    monkeypatch.setenv("STATE_DIRECTORY", str(tmp_path))
    write_status(tmp_path / "status.json", _status(at_s=time.monotonic()))
    assert main(["health"]) == 0
