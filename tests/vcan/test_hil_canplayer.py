"""HIL: ``canplayer`` plays a virtual-ECU log onto vcan0 through the live gateway, recorded by
``candump -L``; malformed and wrong-CRC frames from ``cansend`` are mixed into the same run.

One run serves both tests (a gateway start costs seconds in the emulated VM): the log is
``roadest-can ecu --scenario paper_100hz --log`` (inputs at 100 Hz), the gateway runs
``configs/hil/gateway_100hz.yaml`` (loop lowered to 100 Hz for the VM). About 3 s into the play,
``cansend`` puts WheelSpeed frames of the wrong length, remote frames and WheelSpeed frames with
a damaged CRC on 0x100. The recording is decoded with ``python -m cantools decode`` (the
cantools command line, not our decoder) and its theta trajectory is compared with
``roadest-can replay`` of the same input log: a replay has no bus, exact ticks, and none of the
injected frames, so agreement also shows that the bad frames changed nothing.

The tolerance. Live ticks are not on the replay's grid, the gateway's output lags its input by
its processing time (milliseconds natively, tens of ms under TCG), and RoadEstimate quantises
theta to 0.002. Theta moves at most about 0.25 in 0.5 s (the step at 2 s, which the filter
follows over about a second), so a lag of 50 ms costs less than 0.025 there and nothing on the
plateaus: RMS_TOLERANCE = 0.03 over 0.5-12 s of log time, and MAX_TOLERANCE = 0.1 at any point,
on the trajectories smoothed over 0.25 s (unsmoothed, sampling theta's per-update steps at other
instants alone gave RMS 0.039 in the VM).
A gateway that reads the frames differently (a dropped or doubled input, a rejected frame that
changed the counter or freshness state) moves the trajectory by far more.
"""

from __future__ import annotations

import re
import subprocess
import sys
import time
from dataclasses import dataclass
from pathlib import Path

import can
import numpy as np
import pytest
from hil_helpers import REPO, Procs, ecu_log, gateway_config, stats_lines
from vcan_helpers import CHANNEL, Candump, run_tool

from roadest_can.canlog import parse_line
from roadest_can.protocol.codec import Encoder, decode_frame

pytestmark = pytest.mark.vcan

DBC = "dbc/roadest.dbc"
RMS_TOLERANCE = 0.03
MAX_TOLERANCE = 0.1
SMOOTH_TICKS = 25  #: RoadEstimate periods (10 ms): trajectories compared smoothed over 0.25 s
COMPARED_FROM_S, COMPARED_UNTIL_S = 0.5, 12.0  #: s of log time
N_WRONG_DLC, N_REMOTE, N_BAD_CRC = 7, 3, 5
DECODED = re.compile(
    r"^\((?P<t>[0-9.]+)\) \S+ 300#\S+ :: RoadEstimate\(.*\btheta: (?P<theta>[0-9.]+)"
)


@dataclass(frozen=True)
class PlayedRun:
    recording: Path  #: candump -L of the whole play
    replay_csv: Path
    gateway_log: str


def bad_crc_frame() -> str:
    """A WheelSpeed frame with a valid layout and counter and a damaged CRC byte (cansend)."""
    data = bytearray(Encoder().wheel_speed(0.0, 100.0).data)
    data[0] ^= 0x5A
    return f"100#{data.hex().upper()}"


@pytest.fixture(scope="module")
def played(tmp_path_factory: pytest.TempPathFactory) -> PlayedRun:
    work = tmp_path_factory.mktemp("played")
    log = ecu_log(tmp_path_factory, "--scenario", "paper_100hz")
    config = gateway_config(work)
    procs = Procs(work)
    tx = can.Bus(interface="socketcan", channel=CHANNEL)
    try:
        gateway = procs.gateway(config)
        recorder = Candump(CHANNEL, tx)
        recorder.wait_listening()
        player = procs.start("canplayer", "canplayer", "-I", str(log), f"{CHANNEL}={CHANNEL}")
        time.sleep(3.0)
        for _ in range(N_WRONG_DLC):
            run_tool("cansend", CHANNEL, "100#0102")  # WheelSpeed has 5 bytes
        for _ in range(N_REMOTE):
            run_tool("cansend", CHANNEL, "100#R")
        for _ in range(N_BAD_CRC):
            run_tool("cansend", CHANNEL, bad_crc_frame())
        assert player.wait_exit(120) == 0, player.text()
        time.sleep(1.0)  # the last estimates and a final EstimatorStatus
        lines = recorder.stop()
        assert gateway.stop() == 0, gateway.text()
    finally:
        procs.close()
        tx.shutdown()
    recording = work / "recording.log"
    recording.write_text("".join(f"{line}\n" for line in lines))
    replay_csv = work / "replay.csv"
    done = subprocess.run(
        [sys.executable, "-m", "roadest_can", "replay", str(log), "--out", str(work / "rep.log"),
         "--config", str(config), "--csv", str(replay_csv), "--quiet"],
        capture_output=True, text=True, timeout=600, check=False,
    )  # fmt: skip
    assert done.returncode == 0, done.stderr
    return PlayedRun(recording, replay_csv, gateway.text())


def cantools_thetas(recording: Path) -> tuple[np.ndarray, np.ndarray]:
    """(t, theta) of the RoadEstimate lines, decoded by ``python -m cantools decode``."""
    done = subprocess.run(
        [sys.executable, "-m", "cantools", "decode", "--single-line", str(REPO / DBC)],
        input=recording.read_text(), capture_output=True, text=True, timeout=600, check=False,
    )  # fmt: skip
    assert done.returncode == 0, done.stderr
    rows = [m for m in map(DECODED.match, done.stdout.splitlines()) if m]
    return np.array([float(m["t"]) for m in rows]), np.array([float(m["theta"]) for m in rows])


def first_input_time(recording: Path) -> float:
    for line in recording.read_text().splitlines():
        stamp, _, frame = line.split(" ", 2)
        if frame.startswith(("100#", "101#")):
            return float(stamp[1:-1])
    pytest.fail(f"no WheelSpeed/WheelTorque frame in {recording}")


def test_recorded_estimates_decode_with_cantools_and_match_replay(played):
    t_live, theta_live = cantools_thetas(played.recording)
    assert len(t_live) > 300, "too few RoadEstimate frames decoded by cantools"
    t_live = t_live - first_input_time(played.recording)  # log time: the log starts at 0.0
    replay = np.genfromtxt(played.replay_csv, delimiter=",", names=True, dtype=None, encoding=None)
    t_rep, theta_rep = replay["t_s"], replay["theta"]
    keep = (t_rep >= COMPARED_FROM_S) & (t_rep <= COMPARED_UNTIL_S)
    assert t_live[0] < COMPARED_FROM_S and t_live[-1] > COMPARED_UNTIL_S  # the run covers it all
    order = np.argsort(t_live)
    live_on_grid = np.interp(t_rep[keep], t_live[order], theta_live[order])
    # theta steps at every wheel-speed update (10 ms here); live and replay sample that staircase
    # at different instants, which alone differs by the per-update noise. Compare the trajectories
    # smoothed over SMOOTH_TICKS ticks instead.
    window = np.ones(SMOOTH_TICKS) / SMOOTH_TICKS
    diff = np.convolve(live_on_grid, window, "valid") - np.convolve(
        theta_rep[keep], window, "valid"
    )
    rms, worst = float(np.sqrt(np.mean(diff**2))), float(np.max(np.abs(diff)))
    print(f"HIL canplayer vs replay: RMS {rms:.4f}, max {worst:.4f} over {keep.sum()} ticks")
    assert theta_rep[keep].max() - theta_rep[keep].min() > 0.4  # the trajectory moves (1 -> 1.67)
    assert rms < RMS_TOLERANCE
    assert worst < MAX_TOLERANCE


def test_malformed_and_wrong_crc_frames_are_counted_on_the_bus(played):
    lines = played.recording.read_text().splitlines()
    statuses = [frame for frame in map(str.split, lines) if frame[2].startswith("301#")]
    assert statuses, "no EstimatorStatus frames recorded"
    _, last = decode_frame(parse_line(" ".join(statuses[-1])))  # type: ignore[arg-type]
    assert last["rejected_format"] == N_WRONG_DLC + N_REMOTE
    assert last["rejected_e2e"] == N_BAD_CRC
    assert last["rejected_value"] == 0
    final = stats_lines(played.gateway_log)[-1]
    assert set(final["rejected"].split(",")) == {
        f"wrong_dlc={N_WRONG_DLC}",
        f"remote_frame={N_REMOTE}",
        f"crc_mismatch={N_BAD_CRC}",
    }
    assert final["ignored"] == "0"  # the kernel filter kept SimTruth and the sentinels out
