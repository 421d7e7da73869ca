"""Our encoded frames, written as candump -L text, decoded by the real ``cantools decode``."""

from __future__ import annotations

import subprocess
import sys

import can

from roadest_can.protocol import Status
from roadest_can.resources import dbc_path


def test_cantools_decode_cli_reads_our_frames(encoder, tmp_path) -> None:
    frames = [
        encoder.wheel_speed(1.0, 12.5),
        encoder.wheel_torque(1.0, -1.25),
        encoder.road_estimate(1.01, 1.25, 0.72, 20.0, 5.5, 0.05, Status.LOW_EXCITATION),
        encoder.estimator_status(1.1, 0.02, 0.3, 1, 2, 3, 4),
        encoder.sim_truth(1.01, 2.5, 19.9, 0.001),
    ]
    log = tmp_path / "frames.log"
    with can.CanutilsLogWriter(log, channel="vcan0") as writer:  # the candump -L format
        for msg in frames:
            writer.on_message_received(msg)
    text = log.read_text()
    assert text.splitlines()[0].startswith("(1.000000) vcan0 100#")
    result = subprocess.run(
        [sys.executable, "-m", "cantools", "decode", "--single-line", str(dbc_path())],
        input=text,
        capture_output=True,
        text=True,
        timeout=60,
        check=True,
    )
    lines = result.stdout.splitlines()
    assert len(lines) == len(frames), result.stdout
    assert "WheelSpeed(" in lines[0] and "omega: 12.5 rad/s" in lines[0]
    assert "WheelTorque(" in lines[1] and "torque: -1.25 N m" in lines[1]
    assert "RoadEstimate(" in lines[2] and "status: LOW_EXCITATION" in lines[2]
    assert "theta: 1.25" in lines[2] and "v_est: 20.0 m/s" in lines[2]
    assert "EstimatorStatus(" in lines[3] and "rejected_value: 3 frames" in lines[3]
    assert "SimTruth(" in lines[4] and "theta: 2.5" in lines[4]
    for line in lines:
        assert "counter: 0" in line and "crc: " in line
