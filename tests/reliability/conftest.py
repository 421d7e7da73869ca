"""Fixtures of the reliability tests: small hand-made logs and configs, the CLI run as a process."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import pytest

from roadest_can.ecu.player import write_log
from roadest_can.ecu.traffic import TrafficConfig, generate
from roadest_can.gateway.config import GatewayConfig, load_gateway_config
from roadest_can.physics.params import load_vehicle_params
from roadest_can.physics.scenario import load_scenario


@pytest.fixture(scope="session")
def short_log(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """Two seconds of the paper scenario from the virtual ECU (candump -L, starts at 1000 s)."""
    path = tmp_path_factory.mktemp("logs") / "short.log"
    scenario = load_scenario("paper").replace(duration_s=2.0)
    traffic = TrafficConfig(start_time_s=1000.0)
    write_log(generate(scenario, load_vehicle_params(), traffic), path)
    return path


@pytest.fixture
def config() -> GatewayConfig:
    """The shipped default config, with no state or status files."""
    cfg = load_gateway_config()
    return dataclasses.replace(
        cfg, state=dataclasses.replace(cfg.state, file=None, status_file=None)
    )
