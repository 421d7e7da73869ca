"""`roadest-can fleet --workers N` on a LocalCluster: outputs equal replay's; table; reruns."""

from __future__ import annotations

import json
import re
from pathlib import Path

import pandas as pd
import pytest
from fleet_helpers import CORRUPT, CORRUPT_LINE, GOOD, START_S, TRUNCATED, output_dir, run_fleet

from roadest_can.fleet.task import COLUMNS, ESTIMATES_CSV, ESTIMATES_LOG, RESULT_JSON

pytestmark = pytest.mark.slow
ALL = GOOD + (CORRUPT, TRUNCATED)


@pytest.fixture(scope="module")
def runs(fleet_dir: Path, tmp_path_factory: pytest.TempPathFactory) -> dict[int, Path]:
    """The fleet replayed on a local cluster of 1 and of 2 workers: ``{workers: out dir}``."""
    outs = {}
    for workers in (1, 2):
        out = tmp_path_factory.mktemp(f"out{workers}")
        done = run_fleet(str(fleet_dir), "--out", str(out), "--workers", str(workers),
                         "--dashboard", "127.0.0.1:0", tty=workers == 1)  # fmt: skip
        assert f"{len(ALL)} logs: {len(GOOD)} replayed, 0 reused" in done.stderr, done.stderr
        assert re.search(r"dashboard at http://127\.0\.0\.1:\d+/status", done.stderr)
        bar = re.search(rf"{len(ALL)}/{len(ALL)} \[.*\d+\.\d+ h of log, 2 failed, 0 reused",
                        done.stderr)  # fmt: skip
        assert (bar is not None) == (workers == 1), done.stderr  # on a terminal only
        assert " INFO distributed" not in done.stderr  # the cluster's chatter stays quiet
        outs[workers] = out
    return outs


@pytest.mark.parametrize("workers", [1, 2])
def test_every_log_output_is_byte_identical_to_replay(runs, fleet_dir, references, workers):
    for name in GOOD:
        out = output_dir(runs[workers], fleet_dir / name)
        assert (out / ESTIMATES_LOG).read_bytes() == references[name][0], name
        assert (out / ESTIMATES_CSV).read_bytes() == references[name][1], name


def test_table_has_a_row_per_log_with_its_figures(runs, fleet_dir):
    table = pd.read_parquet(runs[2] / "fleet.parquet")
    assert list(table.columns) == list(COLUMNS)
    rows = {
        str(Path(s).relative_to(fleet_dir)): r
        for s, r in zip(table.source, table.to_dict("records"), strict=True)
    }  # noqa: E501
    assert sorted(rows) == sorted(ALL)
    for name in GOOD:
        row = rows[name]
        assert pd.isna(row["error"]), row["error"]
        assert row["vehicle"] == name.split("/")[0]
        assert row["frames_in"] > 0 and row["estimates"] > 0
        assert row["accepted"] + row["ignored"] + row["rejected_total"] <= row["frames_in"]
        status_s = sum(row[c] for c in COLUMNS if c.startswith("s_status_"))
        road_s = sum(row[c] for c in COLUMNS if c.startswith("s_road_"))
        assert status_s == pytest.approx(road_s)
        assert status_s == pytest.approx(row["duration_s"], abs=0.05)  # ticks cover the log
        assert row["config_digest"] == rows[GOOD[0]]["config_digest"]
        assert len(row["input_digest"]) == 64
    paper = rows["carA/paper.log"]
    assert paper["start_time_s"] == START_S
    assert paper["start_time_utc"] == pd.Timestamp(START_S, unit="s", tz="UTC")
    assert paper["channel"] == "can0" and paper["log_format"] == "candump"
    assert paper["rejected_total"] == 0
    assert paper["accepted"] + paper["ignored"] == paper["frames_in"]
    assert rows["carA/ice_patch.log.gz"]["log_format"] == "candump+gzip"
    assert rows["carC/blf_named.log"]["log_format"] == "blf"
    assert rows["carC/drive.blf.gz"]["log_format"] == "blf+gzip"
    # the ice patch: a low-friction event inside 3-6 s of the drive, below the wet band
    ice = rows["carA/ice_patch.log.gz"]
    events = json.loads(ice["events_json"])
    assert ice["low_friction_events"] == len(events) >= 1
    assert ice["mu_max_min"] < 0.5
    for event in events:
        assert START_S + 600.0 + 3.0 <= event["start_s"] < event["end_s"] <= START_S + 600.0 + 7.0
        assert event["road_class"] in ("snow", "ice")
    assert rows["carA/paper.log"]["low_friction_events"] == 0
    assert rows["carA/paper.log"]["theta_p05"] <= rows["carA/paper.log"]["theta_p95"]


def test_corrupt_and_truncated_logs_are_rows_with_their_error(runs, fleet_dir):
    table = pd.read_csv(runs[1] / "fleet.csv")
    errors = dict(zip(table.source, table.error, strict=True))
    assert f":{CORRUPT_LINE}: " in errors[str(fleet_dir / CORRUPT)]  # file:line: problem
    assert "EOFError" in errors[str(fleet_dir / TRUNCATED)]
    for name in (CORRUPT, TRUNCATED):
        assert not output_dir(runs[1], fleet_dir / name).exists()  # no outputs of a failed log


def test_tables_agree_whatever_the_number_of_workers(runs):
    one, two = (pd.read_parquet(runs[n] / "fleet.parquet") for n in (1, 2))
    drop = ["replay_wall_s"]
    pd.testing.assert_frame_equal(one.drop(columns=drop), two.drop(columns=drop))


def test_summary_and_figure(runs, fleet_dir):
    text = (runs[2] / "fleet.md").read_text()
    assert f"{len(ALL)} logs: {len(GOOD)} replayed, 0 reused (outputs current), 2 failed" in text
    assert str(fleet_dir / CORRUPT) in text and "| carA | 2 |" in text
    assert (runs[2] / "fleet.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_rerun_redoes_only_the_log_whose_output_was_deleted(runs, fleet_dir):
    out = runs[2]
    paper = output_dir(out, fleet_dir / "carA/paper.log")
    expected = (paper / ESTIMATES_CSV).read_bytes()
    (paper / ESTIMATES_CSV).unlink()
    stamps = {name: (output_dir(out, fleet_dir / name) / RESULT_JSON).stat().st_mtime_ns
              for name in GOOD if name != "carA/paper.log"}  # fmt: skip
    done = run_fleet(str(fleet_dir), "--out", str(out), "--workers", "1",
                     "--dashboard", "127.0.0.1:0")  # fmt: skip
    assert f"{len(ALL)} logs: 1 replayed, {len(GOOD) - 1} reused" in done.stderr, done.stderr
    assert (paper / ESTIMATES_CSV).read_bytes() == expected
    for name, stamp in stamps.items():
        assert (output_dir(out, fleet_dir / name) / RESULT_JSON).stat().st_mtime_ns == stamp
