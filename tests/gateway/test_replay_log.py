"""Replay of virtual-ECU logs: accuracy against the truth, determinism, outputs, rates, regimes."""

from __future__ import annotations

import csv
import filecmp

import pytest

from roadest_can.canlog import iter_log
from roadest_can.replay import replay

#: theta ISE bounds; measured with the default config (change_ekf, R = 0.1) through replay:
#: paper 0.022, paper_traction 0.039, paper at 100 Hz 0.063, ice_patch 0.67 (seed of the scenario)
ISE_BOUND = {"paper": 0.05, "paper_traction": 0.08, "paper_100hz": 0.12, "ice_patch": 0.9}


@pytest.mark.parametrize("scenario", ["paper", "paper_traction", "ice_patch"])
def test_replay_tracks_theta(make_log, config, score, tmp_path, scenario):
    log = make_log(scenario)
    out = tmp_path / "out.log"
    report = replay(log, out, config)
    result = score(log, out)
    assert report.final is not None
    assert result.estimates >= 900  # 10-12 s at 10 ms
    assert result.ise_theta < ISE_BOUND[scenario], result


def test_replay_at_100_hz_input(make_log, config, score, tmp_path):
    """Real vehicles send wheel speeds at 50-100 Hz: the default config must work there too."""
    log = make_log("paper", rate=100.0)
    out = tmp_path / "out.log"
    replay(log, out, config)
    result = score(log, out)
    assert result.ise_theta < ISE_BOUND["paper_100hz"], result


def test_replay_is_byte_identical(make_log, config, tmp_path):
    log = make_log("paper")
    a, b = tmp_path / "a.log", tmp_path / "b.log"
    replay(log, a, config, csv_path=tmp_path / "a.csv")
    replay(log, b, config, csv_path=tmp_path / "b.csv")
    assert filecmp.cmp(a, b, shallow=False)
    assert filecmp.cmp(tmp_path / "a.csv", tmp_path / "b.csv", shallow=False)


def test_replay_writes_estimates_at_their_cycle_times(make_log, config, tmp_path):
    log = make_log("paper")
    out, est = tmp_path / "out.log", tmp_path / "est.csv"
    report = replay(log, out, config, csv_path=est)
    frames = list(iter_log(out))
    ids = [f.arbitration_id for f in frames]
    road = [f.timestamp for f in frames if f.arbitration_id == 0x300]
    status = [f.timestamp for f in frames if f.arbitration_id == 0x301]
    assert set(ids) == {0x300, 0x301}
    assert len(road) == pytest.approx(report.log_duration_s / 0.010, abs=2)
    assert len(status) == pytest.approx(report.log_duration_s / 0.100, abs=2)
    steps = {round(b - a, 6) for a, b in zip(road, road[1:], strict=False)}
    assert steps == {0.01}
    with est.open() as f:
        rows = list(csv.DictReader(f))
    assert len(rows) == len(road)
    assert float(rows[-1]["theta"]) == pytest.approx(report.final.theta)
    assert rows[-1]["status"] == report.final.status.name


def test_replay_merge_keeps_the_input(make_log, config, tmp_path):
    log = make_log("paper")
    out = tmp_path / "merged.log"
    report = replay(log, out, config, merge=True)
    frames = list(iter_log(out))
    n_in = sum(1 for f in frames if f.arbitration_id in (0x100, 0x101, 0x7F0))
    assert n_in == report.frames_in
    times = [f.timestamp for f in frames]
    assert times == sorted(times)
