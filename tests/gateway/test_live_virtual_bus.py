"""The gateway end to end, live, on python-can's in-process virtual bus with the virtual ECU.

The ECU plays the paper scenario in real time, the gateway daemon runs its normal 1 kHz loop, a
scorer on a third connection records everything. Then the recording is replayed through
``roadest-can replay``: live and replay must agree.
"""

from __future__ import annotations

import dataclasses
import json

import numpy as np
import pytest

from roadest_can.canlog import iter_log
from roadest_can.demo import run_demo
from roadest_can.physics.scenario import load_scenario
from roadest_can.protocol.codec import decode_frame
from roadest_can.replay import replay

#: theta ISE live over the 12 s paper scenario. Replay of the same traffic gives 0.022 and so did
#: the last live run (`roadest-can demo`, load average 2.7). Live adds the real-time jitter of
#: three Python threads; before the ECU simulated ahead of playing and the core stopped predicting
#: past the newest sample, runs on a loaded machine reached 0.75. 0.3 leaves room for load.
LIVE_ISE_BOUND = 0.3
#: s, RoadEstimate cycle of the default config
ESTIMATE_PERIOD_S = 0.010
#: share of frames (ECU) or cycles (gateway) skipped late above which a run was not real time
REAL_TIME_SHARE = 0.1
#: RMS difference of the theta trajectories, live vs replay of the recording (interpolated)
LIVE_VS_REPLAY_RMS = 0.05


def _theta_track(path):
    t, theta = [], []
    for frame in iter_log(path, ids={0x300}):
        if frame.arbitration_id == 0x300:
            t.append(frame.timestamp)
            theta.append(decode_frame(frame)[1]["theta"])
    return np.array(t), np.array(theta)


@pytest.mark.slow
def test_live_gateway_tracks_theta_and_agrees_with_replay(config, tmp_path):
    live_config = config.with_bus("virtual:test-live")
    live_config = dataclasses.replace(
        live_config, loop=dataclasses.replace(live_config.loop, stats_interval_s=0.0),
        state=dataclasses.replace(live_config.state, status_file=str(tmp_path / "status.json")),
    )  # fmt: skip
    recording = tmp_path / "bus.log"
    score, plot, summary = run_demo(
        load_scenario("paper"), live_config, tmp_path / "demo", live=False, record=recording
    )
    assert plot.exists() and summary.exists()
    # the summary's stats line is the gateway's as the loop ended, before its bus closed
    assert " bus=up " in json.loads(summary.read_text())["gateway"]
    # The books, whatever the load: each RoadEstimate deadline of the gateway's run (which
    # spans the scenario, and more) was sent or counted skipped (docs/gateway.md)
    record = json.loads(summary.read_text())
    stats = dict(part.split("=", 1) for part in record["gateway"].split() if "=" in part)
    sent, skipped = int(stats["estimates"]), int(stats["skipped"])
    assert sent + skipped >= score.duration_s / ESTIMATE_PERIOD_S - 1, (score, stats)
    assert score.estimates <= sent
    # The ISE measures the loop only if it ran in real time: an ECU thread that skipped a tenth
    # of its frames (late), or a gateway that skipped a tenth of its cycles, ran another
    # experiment (a host too busy for three real-time threads); live against replay below
    # holds whatever the load
    ecu = record["ecu"]
    late_share = ecu["late_skipped"] / (ecu["sent"] + ecu["late_skipped"])
    if late_share < REAL_TIME_SHARE and skipped / (sent + skipped) < REAL_TIME_SHARE:
        assert score.ise_theta < LIVE_ISE_BOUND, score
    else:
        print(f"not real time ({late_share:.0%} of ECU frames, {skipped} cycles skipped): ISE")

    replayed = tmp_path / "replayed.log"
    replay(recording, replayed, config)
    t_live, th_live = _theta_track(recording)
    t_rep, th_rep = _theta_track(replayed)
    # compare after the first second (start-up differs: the live loop starts before the ECU)
    start = max(t_live[0], t_rep[0]) + 1.0
    grid = np.arange(start, min(t_live[-1], t_rep[-1]), 0.01)
    diff = np.interp(grid, t_live, th_live) - np.interp(grid, t_rep, th_rep)
    rms = float(np.sqrt(np.mean(diff**2)))
    assert rms < LIVE_VS_REPLAY_RMS, rms
