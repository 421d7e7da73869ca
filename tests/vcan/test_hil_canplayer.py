"""HIL: ``canplayer`` plays a virtual-ECU log onto vcan0 through the live gateway, recorded by
``candump -L``; malformed and wrong-CRC frames from ``cansend`` are mixed into the same run.

One run serves both tests (a gateway start costs seconds in the emulated VM): the log is
``roadest-can ecu --scenario paper_100hz --log`` (inputs at 100 Hz), the gateway runs
``configs/hil/gateway_100hz.yaml`` (loop lowered to 100 Hz for the VM). About 3 s into the play,
``cansend`` puts WheelSpeed frames of the wrong length, remote frames and WheelSpeed frames with
a damaged CRC on 0x100. The recording is decoded with ``python -m cantools decode`` (the
cantools command line, not our decoder) and its theta trajectory is compared with
``roadest-can replay`` of the input frames the gateway received, as candump recorded them on the
bus (their receive times, so canplayer's own timing, which a loaded machine bends, is the same on
both sides), less the injected frames: a replay has no bus, exact ticks, and none of the injected
frames, so agreement also shows that the bad frames changed nothing.

The rule. The filter applies each input at its own timestamp, in time order, whatever the tick
it arrives in, so live and replay go through the same states; a live RoadEstimate shows the state
after the inputs received before its tick, late by however long the gateway took to send it (a
loaded machine stretches that, so no bound on the lag is assumed). So the live theta sequence is
the replay's, quantised to RoadEstimate's 0.002, sampled at non-decreasing moments no later than
each frame's receive time (plus one replay tick), except for states a replay never shows: those
between two wheel-speed samples less than a replay tick apart, at most one per such pair. And it
ends where the replay ends: after the last input, live holds the replay's final theta.
A gateway that reads the frames differently (a dropped or doubled input, a rejected frame that
changed the counter or freshness state) moves the trajectory by far more.
"""

from __future__ import annotations

import re
import subprocess
import sys
import time
from collections import Counter
from dataclasses import dataclass
from pathlib import Path

import can
import numpy as np
import pytest
from hil_helpers import REPO, Procs, ecu_log, gateway_config, stats_lines, wait_read_all
from vcan_helpers import CHANNEL, Candump, run_tool

from roadest_can.canlog import parse_line
from roadest_can.commands.score import ScoreCollector
from roadest_can.protocol.codec import Encoder, decode_frame

pytestmark = pytest.mark.vcan

DBC = "dbc/roadest.dbc"
PERIOD_S = 0.010  #: s, the loop and RoadEstimate period of configs/hil/gateway_100hz.yaml
THETA_LSB = 0.002 + 1e-9  #: RoadEstimate's theta resolution (rounded or truncated: one step)
COMPARED_FROM_S = 0.5  #: s after the first input frame
#: fewest live estimates compared with the replay: a tenth of the 12 s run's 1,200 cycles, so
#: that a trajectory through the scenario's three theta steps is compared, not a few points
MIN_COMPARED = 120
N_WRONG_DLC, N_REMOTE, N_BAD_CRC = 7, 3, 5
N_INJECTED = N_WRONG_DLC + N_REMOTE + N_BAD_CRC
DECODED = re.compile(
    r"^\((?P<t>[0-9.]+)\) \S+ 300#\S+ :: RoadEstimate\(.*\btheta: (?P<theta>[0-9.]+)"
)


@dataclass(frozen=True)
class PlayedRun:
    recording: Path  #: candump -L of the whole play
    received: Path  #: the input frames of the recording, less the injected ones
    replay_csv: Path
    gateway_log: str
    replay_summary: str  #: the replay's summary line (stderr)
    recorder_dropped: int  #: frames candump's own socket dropped (its DROPCOUNT lines)


def input_frames(log: Path) -> int:
    """The WheelSpeed and WheelTorque frames of a candump log (what the gateway's filters pass)."""
    return sum(1 for line in log.read_text().splitlines()
               if line.split()[2].startswith(("100#", "101#")))  # fmt: skip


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
        # the gateway has read every input frame on the bus and sent what followed from them
        # before the recording stops (a starved gateway works through its queue late; a fixed
        # wait would stop it with the last inputs unread, its final theta an earlier one)
        wait_read_all(work / "status.json", input_frames(log) + N_INJECTED)
        time.sleep(0.5)  # the estimates of the last tick reach candump
        lines = recorder.stop()
        recorder_dropped = recorder.dropped
        assert gateway.stop() == 0, gateway.text()
    finally:
        procs.close()
        tx.shutdown()
    recording = work / "recording.log"
    recording.write_text("".join(f"{line}\n" for line in lines))
    # what the gateway received: the input frames on the bus at their receive times, less the
    # frames cansend injected
    injected = {"100#0102", "100#R", bad_crc_frame()}
    received = work / "received.log"
    received.write_text("".join(
        f"{line}\n" for line in lines
        if (frame := line.split()[2]).startswith(("100#", "101#")) and frame not in injected
    ))  # fmt: skip
    replay_csv = work / "replay.csv"
    done = subprocess.run(
        [sys.executable, "-m", "roadest_can", "replay", str(received),
         "--out", str(work / "rep.log"), "--config", str(config), "--csv", str(replay_csv)],
        capture_output=True, text=True, timeout=600, check=False,
    )  # fmt: skip
    assert done.returncode == 0, done.stderr
    return PlayedRun(
        recording, received, replay_csv, gateway.text(), done.stderr.strip(), recorder_dropped
    )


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


def wheel_speed_times(log: Path) -> np.ndarray:
    return np.array([float(line.split()[0][1:-1]) for line in log.read_text().splitlines()
                     if line.split()[2].startswith("100#")])  # fmt: skip


def test_the_recording_accounts_for_every_roadestimate_cycle(played):
    """The gateway's output rule (docs/gateway.md): each RoadEstimate deadline is sent or, when
    the loop ran late past it, counted skipped on EstimatorStatus (``overruns``). So between the
    first and the last EstimatorStatus of the recording, the RoadEstimates recorded, those the
    E2E counter says are missing (sent, but lost by the recorder's socket) and the cycles
    counted skipped make up span / period, give or take the gateway's worst lateness: whatever
    the load, nothing is lost silently."""
    collector = ScoreCollector()
    for line in played.recording.read_text().splitlines():
        collector.add(parse_line(line))
    books = collector.output_accounting()
    final = stats_lines(played.gateway_log)[-1]
    late_max_s = float(final["late_max"].removesuffix("us")) * 1e-6
    cycles = books["span_s"] / PERIOD_S
    accounted = books["received"] + collector.estimates_lost + books["skipped"]
    slack = late_max_s / PERIOD_S + 1
    print(
        f"HIL canplayer books: {cycles:.0f} cycles, {books['received']} recorded,"
        f" {collector.estimates_lost} lost by the recorder (candump dropped"
        f" {played.recorder_dropped}), {books['skipped']} skipped; late_max {late_max_s:.3f} s"
    )
    assert books["span_s"] > 10.0  # the 12 s scenario, EstimatorStatus every 100 ms
    assert abs(accounted - cycles) <= slack, (cycles, accounted, slack, books, final)
    assert collector.bad_frames == Counter(), collector.bad_frames
    # a frame candump dropped is a counter gap or no frame at all; none was dropped unseen
    assert collector.estimates_lost <= played.recorder_dropped


def test_recorded_estimates_decode_with_cantools_and_match_replay(played):
    t_live, theta_live = cantools_thetas(played.recording)
    # enough estimates for the trajectory to be compared (each cycle is accounted for by the
    # test above; a starved gateway sends fewer and counts the rest skipped)
    assert len(t_live) >= MIN_COMPARED, "too few RoadEstimate frames decoded by cantools"
    order = np.argsort(t_live, kind="stable")
    t_live, theta_live = t_live[order], theta_live[order]
    replay = np.genfromtxt(played.replay_csv, delimiter=",", names=True, dtype=None, encoding=None)
    t_rep, theta_rep = replay["t_s"], replay["theta"]
    t0 = first_input_time(played.recording)  # times from the first input frame on the bus
    compared = t_live - t0 >= COMPARED_FROM_S  # to the end: the gateway holds its final state
    assert compared.sum() >= MIN_COMPARED, "the live estimates do not cover the compared time"
    kept = t_rep - t0 >= COMPARED_FROM_S
    assert theta_rep[kept].max() - theta_rep[kept].min() > 0.4  # the trajectory moves (1 -> 1.67)
    # Live, each RoadEstimate is the filter's state after the inputs received before its tick;
    # replay applies the same inputs at the same times in the same order, so each live theta is
    # one of the replay's values, of a moment at or before the frame went out, and later frames
    # show later moments: the live trajectory is the replay's, sampled late by however long the
    # gateway took (which a loaded machine stretches, so no lag is assumed). The only live states
    # a replay cannot show are those between two wheel-speed samples that came less than a tick
    # apart (replay ticks once per period): at most one per such pair.
    j, unmatched = 0, 0
    for t, theta in zip(t_live[compared], theta_live[compared], strict=True):
        k = j
        while k < len(t_rep) and t_rep[k] <= t + PERIOD_S and abs(theta_rep[k] - theta) > THETA_LSB:
            k += 1
        if k < len(t_rep) and t_rep[k] <= t + PERIOD_S:
            j = k
        else:
            unmatched += 1
    speeds = wheel_speed_times(played.received)
    close_pairs = int(np.sum(np.diff(speeds) < PERIOD_S))
    print(f"HIL canplayer vs replay: {unmatched} of {compared.sum()} live estimates not a replay"
          f" state; {close_pairs} wheel-speed pairs closer than a tick")  # fmt: skip
    why = (played.gateway_log.strip().splitlines()[-1], played.replay_summary)
    print("gateway:", why[0])  # in full: an assertion message is shortened
    print("replay:", why[1])
    late = t_live[compared] - t0
    print(
        "last live estimates (s from the first input, theta):",
        [
            (round(float(a), 3), float(b))
            for a, b in zip(late[-5:], theta_live[compared][-5:], strict=True)
        ],
    )
    tail = zip(t_rep[-5:] - t0, theta_rep[-5:], strict=True)
    print("last replay estimates:", [(round(float(a), 3), float(b)) for a, b in tail])
    assert unmatched <= close_pairs, why
    # ... and it goes all the way: once the inputs end, live holds the replay's final state (a
    # gateway stuck on an early value would match the start of the replay forever)
    assert abs(theta_live[-1] - theta_rep[-1]) <= THETA_LSB, why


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
