"""Theta and its variance survive a restart through the state file."""

from __future__ import annotations

import dataclasses
import json

import pytest

from roadest_can.gateway.assembly import build_core
from roadest_can.gateway.daemon import GatewayDaemon
from roadest_can.gateway.state_file import load_state, save_state
from roadest_can.protocol.codec import Encoder, decode_frame


def drive(core, t0: float, t1: float, omega0: float = 120.0) -> list:
    """Braking traffic (as the paper scenario) from t0 to t1; returns the RoadEstimate values."""
    enc, out = Encoder(), []
    for k in range(int(round((t1 - t0) * 1000))):
        t = t0 + k / 1000
        core.on_frame(enc.wheel_torque(t, -1.8))
        core.on_frame(enc.wheel_speed(t, omega0 - 2.0 * (t - t0)))
        out += [decode_frame(m)[1] for m in core.tick(t + 0.0005) if m.arbitration_id == 0x300]
    return out


def test_state_round_trip(config, tmp_path):
    core = build_core(config)
    drive(core, 0.0, 2.0)
    snapshot = core.snapshot()
    assert snapshot is not None
    path = tmp_path / "state" / "theta-state.json"
    save_state(path, snapshot, saved_at_s=123.0)
    loaded = load_state(path)
    assert loaded == json.loads(json.dumps(snapshot))

    restarted = build_core(config)
    restarted.restore(loaded)
    first = drive(restarted, 10.0, 10.05)[-1]
    assert first["theta"] == pytest.approx(snapshot["theta"], abs=0.01)
    fresh = drive(build_core(config), 10.0, 10.05)[-1]
    assert fresh["theta"] != pytest.approx(snapshot["theta"], abs=0.01)  # the test can fail


@pytest.mark.parametrize(
    "content", ["", "{not json", '{"format": 99}', '{"format": 1, "estimator": {"theta": "NaN"}}']
)
def test_broken_state_file_is_ignored(tmp_path, content):
    path = tmp_path / "theta-state.json"
    path.write_text(content)
    assert load_state(path) is None


def test_daemon_restores_from_its_state_file(config, tmp_path):
    state = tmp_path / "theta-state.json"
    cfg = dataclasses.replace(config, state=dataclasses.replace(config.state, file=str(state)))
    cfg = cfg.with_bus("virtual:state-test")
    save_state(state, {"kind": "pi_ekf", "theta": 2.2}, saved_at_s=0.0)
    daemon = GatewayDaemon(cfg)
    first = drive(daemon.core, 0.0, 0.05)[-1]
    assert first["theta"] == pytest.approx(2.2, abs=0.01)
