"""The gateway core on hand-made frame sequences: freshness, missing torque, bad frames."""

from __future__ import annotations

import dataclasses

import can
import pytest

from roadest_can.gateway.assembly import build_core
from roadest_can.protocol.codec import Encoder, decode_frame
from roadest_can.protocol.status import Status

R = 0.25  # wheel radius of configs/vehicle.yaml


def feed(core, encoder, t0, t1, rate_hz=1000.0, omega=100.0, torque=-1.5, with_torque=True):
    """Constant-speed frames from t0 to t1 at rate_hz, ticking the core at 1 kHz."""
    out = []
    n = int(round((t1 - t0) * 1000))
    every = int(round(1000 / rate_hz))
    for k in range(n):
        t = t0 + k / 1000
        if k % every == 0:
            if with_torque:
                core.on_frame(encoder.wheel_torque(t, torque))
            core.on_frame(encoder.wheel_speed(t, omega))
        out += core.tick(t + 0.0005)
    return out


def road_estimates(frames):
    return [decode_frame(f)[1] for f in frames if f.arbitration_id == 0x300]


def test_stale_wheel_speed_is_reported_and_recovers(config):
    core, enc = build_core(config), Encoder()
    feed(core, enc, 0.0, 1.0)
    assert core.last.status is not Status.SENSOR_TIMEOUT
    theta_before = core.last.theta
    # 0.5 s without any frame: stale after 10 periods (10 ms at 1 kHz)
    out = []
    for k in range(500):
        out += core.tick(1.0 + k / 1000)
    statuses = [e["status"] for e in road_estimates(out)]
    assert statuses[-1] is Status.SENSOR_TIMEOUT
    assert core.last.theta == pytest.approx(theta_before, abs=0.01)  # held, not drifting
    feed(core, enc, 1.5, 2.0)
    assert core.last.status is not Status.SENSOR_TIMEOUT


def test_inputs_at_100_hz_are_fresh(config):
    core, enc = build_core(config), Encoder()
    out = feed(core, enc, 0.0, 2.0, rate_hz=100.0)
    statuses = {e["status"] for e in road_estimates(out)[20:]}
    assert Status.SENSOR_TIMEOUT not in statuses


def test_missing_torque_degrades_and_holds_theta(config):
    core, enc = build_core(config), Encoder()
    feed(core, enc, 0.0, 1.0)
    theta = core.last.theta
    out = feed(core, enc, 1.0, 2.0, with_torque=False)
    last = road_estimates(out)[-1]
    assert last["status"] in (Status.SENSOR_TIMEOUT, Status.DEGRADED)
    assert last["theta"] == pytest.approx(theta, abs=0.01)
    assert last["v_est"] == pytest.approx(R * 100.0, abs=0.1)  # still reports the speed


def test_bad_frames_change_nothing(config):
    """Two cores see the same good traffic; one also gets garbage. Their outputs are identical."""
    clean, dirty = build_core(config), build_core(config)
    enc_a, enc_b = Encoder(), Encoder()
    garbage = Encoder()
    for k in range(1000):
        t = k / 1000
        for core, enc in ((clean, enc_a), (dirty, enc_b)):
            core.on_frame(enc.wheel_torque(t, -1.5))
            core.on_frame(enc.wheel_speed(t, 100.0 - 0.01 * k))
        bad = garbage.wheel_speed(t, 3.0)
        bad.data[0] ^= 0xFF  # CRC mismatch
        dirty.on_frame(bad)
        dirty.on_frame(
            can.Message(timestamp=t, arbitration_id=0x100, is_extended_id=False, data=b"\x00\x01")
        )
        dirty.on_frame(
            can.Message(
                timestamp=t, arbitration_id=0x100, is_extended_id=False, is_remote_frame=True
            )
        )
        dirty.on_frame(
            can.Message(timestamp=t, arbitration_id=0x555, is_extended_id=False, data=b"\x01" * 8)
        )
        a = clean.tick(t + 0.0005)
        b = dirty.tick(t + 0.0005)
        est_a = [m.data for m in a if m.arbitration_id == 0x300]
        est_b = [m.data for m in b if m.arbitration_id == 0x300]
        assert est_a == est_b
    assert dirty.gate.rejected >= 3000
    assert dirty.gate.ignored == 1000
    assert clean.gate.rejected == 0


def test_outputs_can_be_fd(config):
    fd_config = dataclasses.replace(config, outputs=dataclasses.replace(config.outputs, fd=True))
    core, enc = build_core(fd_config), Encoder()
    out = feed(core, enc, 0.0, 0.1)
    assert out and all(m.is_fd for m in out)


def test_samples_of_one_tick_are_applied_in_time_order(config):
    """Between two ticks the wheel speeds arrive before the torques of the same instants (each
    message in its own counter sequence): the core applies them by timestamp, the torque first
    at equal times, and the estimate equals the one from frames sent in that order, exactly."""
    results = []
    for speeds_first in (False, True):
        core, enc = build_core(config), Encoder()
        feed(core, enc, 0.0, 0.5)
        for k in range(200):
            t = 0.5 + k * 0.004
            instants = [t + j * 1e-3 for j in range(4)]  # four samples per 4 ms tick
            torques = [enc.wheel_torque(ti, -1.5 - 0.3 * (j % 2)) for j, ti in enumerate(instants)]
            speeds = [enc.wheel_speed(ti, 99.0) for ti in instants]
            if speeds_first:
                frames = speeds + torques
            else:
                frames = [f for pair in zip(torques, speeds, strict=True) for f in pair]
            for frame in frames:
                core.on_frame(frame)
            core.tick(t + 0.0035)
        assert core.gate.rejected == 0
        est = core.estimator
        results.append((est.t_s, est.theta, tuple(est.x)))
    assert results[0] == results[1]
