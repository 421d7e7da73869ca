"""The daemon's last stats line describes the bus as it was while running, not after closing it."""

from __future__ import annotations

import dataclasses
import logging

from roadest_can.gateway.config import load_gateway_config
from roadest_can.gateway.daemon import GatewayDaemon


def test_stopped_line_reports_the_bus_up(caplog, tmp_path):
    config = load_gateway_config().with_bus("virtual:final-stats")
    config = dataclasses.replace(
        config,
        loop=dataclasses.replace(config.loop, rate_hz=100.0, stats_interval_s=0.0),
        state=dataclasses.replace(config.state, file=None, status_file=str(tmp_path / "s.json")),
    )
    daemon = GatewayDaemon(config, None, max_runtime_s=0.3)
    with caplog.at_level(logging.INFO, logger="roadest_can.gateway.daemon"):
        assert daemon.run() == 0
    stopped = [r.getMessage() for r in caplog.records if r.getMessage().startswith("stopped:")]
    assert len(stopped) == 1
    assert " bus=up " in stopped[0], stopped[0]
