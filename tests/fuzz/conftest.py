"""Fixtures of the fuzz tests: one small valid log per format the replay reads (the seeds)."""

from __future__ import annotations

import gzip

import can
import pytest
from fuzzing import PYTHON_CAN_FORMATS  # noqa: I001  (the test directory is on sys.path)

from roadest_can.canlog import iter_log
from roadest_can.ecu.player import write_log
from roadest_can.ecu.traffic import TrafficConfig, generate
from roadest_can.physics.params import load_vehicle_params
from roadest_can.physics.scenario import load_scenario


@pytest.fixture(scope="session")
def seed_logs(tmp_path_factory: pytest.TempPathFactory) -> dict[str, bytes]:
    """``{suffix: bytes}`` of a 40-frame virtual-ECU log in every format the replay reads."""
    directory = tmp_path_factory.mktemp("seeds")
    candump = directory / "seed.log"
    scenario = load_scenario("paper").replace(duration_s=0.02)
    write_log(
        generate(scenario, load_vehicle_params(), TrafficConfig(start_time_s=1000.0)), candump
    )
    frames = list(iter_log(candump))
    seeds = {"log": candump.read_bytes()}
    for suffix in PYTHON_CAN_FORMATS:
        path = directory / f"seed.{suffix}"
        if suffix == "log.gz":
            path.write_bytes(gzip.compress(candump.read_bytes(), mtime=0))
        else:
            with can.Logger(str(path)) as writer:
                for f in frames:
                    writer.on_message_received(
                        can.Message(timestamp=f.timestamp, arbitration_id=f.arbitration_id,
                                    data=f.data, is_extended_id=f.is_extended_id, channel=0)
                    )  # fmt: skip
        seeds[suffix] = path.read_bytes()
    return seeds
