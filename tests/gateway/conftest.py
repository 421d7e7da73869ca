"""Fixtures of the gateway tests: virtual-ECU logs, configs, a scorer over candump files."""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from pathlib import Path

import pytest

from roadest_can.canlog import iter_log
from roadest_can.ecu.faults import FaultConfig, FaultInjector
from roadest_can.ecu.player import write_log
from roadest_can.ecu.traffic import TrafficConfig, generate
from roadest_can.gateway.config import GatewayConfig, load_gateway_config
from roadest_can.physics.params import load_vehicle_params
from roadest_can.physics.scenario import load_scenario
from roadest_can.protocol.codec import decode_frame
from roadest_can.scoring import Score, ThetaScorer

MakeLog = Callable[..., Path]


@pytest.fixture(scope="session")
def make_log(tmp_path_factory: pytest.TempPathFactory) -> MakeLog:
    """``make_log(scenario, rate=None, **faults)``: a virtual-ECU candump log (cached per args)."""
    cache: dict[tuple, Path] = {}
    params = load_vehicle_params()

    def make(scenario: str = "paper", rate: float | None = None, start: float = 1000.0,
             **faults: float) -> Path:  # fmt: skip
        key = (scenario, rate, start, tuple(sorted(faults.items())))
        if key not in cache:
            path = tmp_path_factory.mktemp("logs") / f"{scenario}.log"
            injector = FaultInjector(FaultConfig(**faults))
            traffic = TrafficConfig(input_rate_hz=rate, start_time_s=start)
            write_log(generate(load_scenario(scenario), params, traffic, injector=injector), path)
            cache[key] = path
        return cache[key]

    return make


@pytest.fixture
def config() -> GatewayConfig:
    """The shipped default config, with no state or status files."""
    cfg = load_gateway_config()
    return dataclasses.replace(
        cfg, state=dataclasses.replace(cfg.state, file=None, status_file=None)
    )


def score_log(*paths: Path) -> Score:
    """Theta ISE of the RoadEstimate frames in ``paths`` against the SimTruth frames in them."""
    scorer = ThetaScorer()
    for path in paths:
        for frame in iter_log(path, ids={0x300, 0x7F0}):
            name, values = decode_frame(frame)  # raises on a bad CRC: every frame must be valid
            if name == "SimTruth":
                scorer.add_truth(frame.timestamp, values["theta"])
            elif name == "RoadEstimate":
                scorer.add_estimate(frame.timestamp, values["theta"])
    return scorer.score()


@pytest.fixture
def score() -> Callable[..., Score]:
    return score_log
