"""Replay follows only time that makes sense: gaps, steps back and bad stamps are not followed."""

from __future__ import annotations

import csv
from pathlib import Path

import can
import pytest

from roadest_can.canlog import iter_log
from roadest_can.protocol.codec import decode_frame
from roadest_can.protocol.status import Status
from roadest_can.replay import replay

PERIOD_S = 0.010  # RoadEstimate


def _lines(log: Path) -> list[str]:
    return log.read_text().splitlines(keepends=True)


def _shifted(lines: list[str], dt_s: float) -> list[str]:
    out = []
    for line in lines:
        stamp, rest = line.split(" ", 1)
        out.append(f"({float(stamp[1:-1]) + dt_s:.6f}) {rest}")
    return out


def _estimates(path: Path) -> list[tuple[float, dict]]:
    return [(f.timestamp, decode_frame(f)[1]) for f in iter_log(path, {0x300})]


def _write(path: Path, lines: list[str]) -> Path:
    path.write_text("".join(lines))
    return path


def test_long_gap_writes_nothing_for_it_and_restarts(tmp_path, short_log, config) -> None:
    lines = _lines(short_log)
    half = len(lines) // 2
    log = _write(tmp_path / "gap.log", lines[:half] + _shifted(lines[half:], 3 * 3600.0))
    out, est_csv = tmp_path / "out.log", tmp_path / "est.csv"
    report = replay(log, out, config, csv_path=est_csv)
    assert (report.segments, report.gaps, report.steps_back) == (2, 1, 0)
    assert report.longest_gap_s == pytest.approx(3 * 3600.0, abs=0.01)
    assert report.log_duration_s == pytest.approx(2.0, abs=0.01)
    estimates = _estimates(out)
    assert len(estimates) == pytest.approx(2.0 / PERIOD_S, abs=4)  # not 3 h of SENSOR_TIMEOUT
    with est_csv.open() as f:
        assert len(list(csv.DictReader(f))) == len(estimates)
    t_resume = 1001.0 + 3 * 3600.0
    before = [e for t, e in estimates if t < t_resume]
    after = [e for t, e in estimates if t >= t_resume]
    assert before and after
    assert before[-1]["status"] is Status.OK
    assert after[0]["status"] is not Status.OK  # a restart is not a converged estimate
    assert "2 segments (1 gap without output, longest 10800.0 s)" in report.summary()


def test_gap_below_the_limit_is_followed(tmp_path, short_log, config) -> None:
    lines = _lines(short_log)
    half = len(lines) // 2
    log = _write(tmp_path / "gap.log", lines[:half] + _shifted(lines[half:], 3.0))
    report = replay(log, tmp_path / "a.log", config)
    assert (report.segments, report.gaps) == (1, 0)
    timeouts = [
        e for _, e in _estimates(tmp_path / "a.log") if e["status"] is Status.SENSOR_TIMEOUT
    ]
    assert len(timeouts) >= 3.0 / PERIOD_S - 5  # a live gateway would say so all along, too
    short = replay(log, tmp_path / "b.log", config, max_gap_s=1.0)
    assert (short.segments, short.gaps) == (2, 1)


def test_time_going_back_starts_a_new_segment(tmp_path, short_log, config) -> None:
    lines = _lines(short_log)
    half = len(lines) // 2
    log = _write(tmp_path / "back.log", lines[:half] + _shifted(lines[half:], -0.9))
    report = replay(log, tmp_path / "out.log", config)
    assert (report.segments, report.gaps, report.steps_back) == (2, 0, 1)
    assert report.rejected["timestamp"] == 0  # not rejected one by one as "before the last"
    estimates = _estimates(tmp_path / "out.log")
    assert len(estimates) == pytest.approx(2.0 / PERIOD_S, abs=4)
    second = estimates[len(estimates) // 2 + 5 :]
    assert second[-1][0] == pytest.approx(1002.0 - 0.9, abs=0.02)  # output up to the log's end
    assert {e["status"] for _, e in second[-20:]} <= {Status.OK, Status.CONVERGING,
                                                     Status.LOW_EXCITATION}  # fmt: skip


def test_frames_slightly_out_of_order_stay_one_segment(tmp_path, short_log, config) -> None:
    lines = _lines(short_log)
    for k in range(100, len(lines) - 1, 50):  # swap neighbours: < 1 ms out of order
        lines[k], lines[k + 1] = lines[k + 1], lines[k]
    report = replay(_write(tmp_path / "swap.log", lines), tmp_path / "out.log", config)
    assert (report.segments, report.steps_back) == (1, 0)


def test_bad_timestamps_are_counted_and_skipped(tmp_path, short_log, config) -> None:
    lines = _lines(short_log)
    bad = ["(nan) vcan0 100#EE000F6612\n", "(inf) vcan0 100#EE000F6612\n",
           "(-1.0) vcan0 101#00\n", "(5e9) vcan0 100#00\n"]  # fmt: skip
    hostile = lines[:10] + bad + lines[10:]
    report = replay(_write(tmp_path / "bad.log", hostile), tmp_path / "out.log", config)
    clean = replay(short_log, tmp_path / "clean.log", config)
    assert report.bad_timestamps == 4 and report.first_bad_timestamp_line == 11
    assert report.segments == 1
    assert report.frames_in == clean.frames_in + 4
    assert (tmp_path / "out.log").read_bytes() == (tmp_path / "clean.log").read_bytes()
    assert "4 frames with a timestamp that is not a time skipped (first at line 11)" in (
        report.summary()
    )


@pytest.mark.parametrize("suffix", ["asc", "blf"])
def test_frames_in_counts_the_same_whatever_the_reader(tmp_path, short_log, config, suffix):
    """One definition of "frames in": every frame of the log, the fast path's skipped ids too."""
    converted = tmp_path / f"log.{suffix}"
    with can.Logger(str(converted)) as writer:
        for f in iter_log(short_log):
            writer.on_message_received(
                can.Message(timestamp=f.timestamp, arbitration_id=f.arbitration_id, data=f.data,
                            is_extended_id=f.is_extended_id, channel=0)
            )  # fmt: skip
    fast = replay(short_log, tmp_path / "a.log", config)
    other = replay(converted, tmp_path / "b.log", config)
    assert fast.frames_in == other.frames_in == len(_lines(short_log))
    assert (fast.ignored, fast.accepted) == (other.ignored, other.accepted)
    assert fast.ignored > 0  # the SimTruth frames: skipped unparsed on the fast path
