"""One log's task without Dask: reuse only of complete, current outputs; failures as rows."""

from __future__ import annotations

import argparse
import dataclasses
import json
import shutil

import pytest
from fleet_helpers import ROOT, replay_reference

from roadest_can.commands.replay import add_config_options, config_from_args
from roadest_can.fleet.digest import config_digest
from roadest_can.fleet.sources import LogSource
from roadest_can.fleet.task import (
    COLUMNS,
    ESTIMATES_CSV,
    ESTIMATES_LOG,
    RESULT_JSON,
    LogJob,
    run_job,
)
from roadest_can.gateway.config import load_gateway_config


@pytest.fixture
def job(fleet_dir, tmp_path):
    log = tmp_path / "in" / "drive.log"
    log.parent.mkdir()
    shutil.copy(fleet_dir / "carA/paper.log", log)
    config = load_gateway_config()
    return LogJob(LogSource(log, "carA"), tmp_path / "out", config, config_digest(config))


def test_second_run_reuses_and_changes_redo(job):
    first = run_job(job)
    assert not first.reused and first.row["error"] is None
    assert list(first.row) == list(COLUMNS)
    again = run_job(job)
    assert again.reused and again.row == json.loads(json.dumps(first.row))

    other = dataclasses.replace(job, config_digest="0" * 64)  # another config
    assert not run_job(other).reused
    assert not run_job(job).reused  # back: the outputs are now of the other digest
    assert run_job(job).reused

    (job.out_dir / ESTIMATES_LOG).write_text("edited\n")  # an output no longer its own
    assert not run_job(job).reused
    with job.source.path.open("a") as log:  # the input grew
        log.write("(1700000012.500000) can0 7FF#00\n")
    redone = run_job(job)
    assert not redone.reused and redone.row["input_digest"] != first.row["input_digest"]


def test_failed_log_leaves_no_outputs_and_is_retried(job):
    assert run_job(job).row["error"] is None
    job.source.path.write_text("(1700000000.000000) can0 101#00\nnot a line\n")
    failed = run_job(job)
    assert failed.row["error"].startswith("InputFileError: ") and ":2: " in failed.row["error"]
    assert not job.out_dir.exists()
    assert failed.row["source"] == str(job.source.path) and failed.row["vehicle"] == "carA"
    job.source.path.unlink()
    missing = run_job(job)
    assert "No such file" in missing.row["error"] or "not found" in missing.row["error"]


def test_outputs_are_replaced_whole(job):
    run_job(job)
    names = sorted(p.name for p in job.out_dir.iterdir())
    assert names == sorted([ESTIMATES_LOG, ESTIMATES_CSV, RESULT_JSON])  # no temporaries left
    result = json.loads((job.out_dir / RESULT_JSON).read_text())
    assert result["config_digest"] == job.config_digest
    assert set(result["outputs"]) == {ESTIMATES_LOG, ESTIMATES_CSV}


def test_vehicle_map_and_profile_as_replay_takes_them(tmp_path):
    """The real RAV4 log with ``--signal-map``/``--vehicle``: the task's outputs equal
    ``roadest-can replay`` with the same flags, and the road class is the vehicle core's."""
    log = ROOT / "data/rav4_2019/2020-02-03-14-31-11_rav4_2019.candump.log"
    flags = ["--signal-map", str(ROOT / "configs/signal_maps/toyota_rav4_2019.yaml"),
             "--vehicle", "compact_suv"]  # fmt: skip
    parser = argparse.ArgumentParser()
    add_config_options(parser)
    config = config_from_args(parser.parse_args(flags))
    job = LogJob(LogSource(log, ""), tmp_path / "out", config, config_digest(config))
    outcome = run_job(job)
    assert outcome.row["error"] is None
    assert outcome.row["road_class_source"] == "csv" and outcome.row["estimator"] == "vehicle"
    assert outcome.row["config_digest"] != config_digest(load_gateway_config())
    expected = replay_reference(log, tmp_path / "ref", *flags)
    assert (job.out_dir / ESTIMATES_LOG).read_bytes() == expected[0]
    assert (job.out_dir / ESTIMATES_CSV).read_bytes() == expected[1]
