"""Round trips of every message through the encoder and decode_frame, with E2E."""

from __future__ import annotations

import math

import numpy as np
import pytest
from cantools.autosar.end_to_end import compute_profile2_crc

from roadest_can.errors import FrameError, InvalidInputError
from roadest_can.protocol import Status, decode_frame


def assert_e2e(msg, counter: int) -> None:
    data = bytes(msg.data)
    assert data[0] == compute_profile2_crc(data, msg.arbitration_id & 0xFF)
    assert data[1] & 0x0F == counter


def test_wheel_speed_and_torque_round_trip(encoder) -> None:
    rng = np.random.default_rng(1)
    for i in range(200):
        omega = float(rng.uniform(-100, 400))
        torque = float(rng.uniform(-800, 800))
        ws = encoder.wheel_speed(0.001 * i, omega)
        wt = encoder.wheel_torque(0.001 * i, torque)
        assert ws.arbitration_id == 0x100 and wt.arbitration_id == 0x101
        assert not ws.is_extended_id and not ws.is_fd and ws.timestamp == 0.001 * i
        assert_e2e(ws, i % 16)
        assert_e2e(wt, i % 16)
        name, values = decode_frame(ws)
        assert name == "WheelSpeed" and values["omega"] == pytest.approx(omega, abs=0.5e-4)
        name, values = decode_frame(wt)
        assert name == "WheelTorque" and values["torque"] == pytest.approx(torque, abs=0.5e-4)


def test_road_estimate_round_trip(encoder) -> None:
    for i, status in enumerate(Status):
        msg = encoder.road_estimate(
            0.01 * i,
            theta=1.25,
            mu_max=0.72,
            v_est=20.3,
            friction_force=-5.5,
            slip=0.05,
            status=status,
        )
        assert_e2e(msg, i)
        name, values = decode_frame(msg)
        assert name == "RoadEstimate"
        assert values["status"] is status
        assert values["theta"] == pytest.approx(1.25, abs=0.001)
        assert values["mu_max"] == pytest.approx(0.72, abs=0.005)
        assert values["v_est"] == pytest.approx(20.3, abs=0.05)
        assert values["friction_force"] == pytest.approx(-5.5, abs=0.05)
        assert values["slip"] == pytest.approx(0.05, abs=0.004)


def test_estimator_status_round_trip_counts_modulo_256(encoder) -> None:
    msg = encoder.estimator_status(1.0, 0.0123, -0.37, 300, 7, 256 + 9, 1000)
    name, values = decode_frame(msg)
    assert name == "EstimatorStatus"
    assert values["theta_std"] == pytest.approx(0.0123, abs=0.001)
    assert values["innovation"] == pytest.approx(-0.37, abs=0.005)
    assert (values["rejected_format"], values["rejected_e2e"], values["rejected_value"]) == (
        44,
        7,
        9,
    )
    assert values["overruns"] == 1000 % 256


def test_sim_truth_round_trip(encoder) -> None:
    msg = encoder.sim_truth(0.5, theta=1 / 0.6, v_m_s=27.5, z_m=-0.0123456)
    name, values = decode_frame(msg)
    assert name == "SimTruth"
    assert values["theta"] == pytest.approx(1 / 0.6, abs=0.5e-4)
    assert values["v"] == pytest.approx(27.5, abs=0.001)
    assert values["z"] == pytest.approx(-0.0123456, abs=1e-7)


def test_counters_are_per_message_and_wrap(encoder) -> None:
    for i in range(40):
        assert_e2e(encoder.wheel_speed(0.0, 1.0), i % 16)
    assert_e2e(encoder.sim_truth(0.0, 1.0, 1.0, 0.0), 0)


def test_estimates_saturate_inputs_raise(encoder) -> None:
    msg = encoder.road_estimate(0.0, 12.0, 0.1, -3.0, 1e4, 0.0, Status.OK)
    _, values = decode_frame(msg)
    assert values["theta"] == pytest.approx(8.0) and values["v_est"] == 0.0
    assert values["friction_force"] == pytest.approx(100.0)
    assert encoder.saturated == {
        "RoadEstimate.theta": 1,
        "RoadEstimate.v_est": 1,
        "RoadEstimate.friction_force": 1,
    }
    with pytest.raises(InvalidInputError, match="outside"):
        encoder.wheel_speed(0.0, 1000.0)
    for bad in (math.nan, math.inf):
        with pytest.raises(InvalidInputError, match="not finite"):
            encoder.road_estimate(0.0, bad, 0.1, 1.0, 1.0, 0.0, Status.OK)


def test_decode_frame_checks_e2e(encoder) -> None:
    msg = encoder.wheel_speed(0.0, 3.0)
    msg.data[2] ^= 0x01
    with pytest.raises(FrameError, match="crc_mismatch"):
        decode_frame(msg)
    msg = encoder.wheel_speed(0.0, 3.0)
    msg.arbitration_id = 0x555
    with pytest.raises(FrameError, match="unknown_id"):
        decode_frame(msg)
