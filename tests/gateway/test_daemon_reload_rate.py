"""A reload that changes ``loop.rate_hz`` moves the running loop onto the new rate."""

from __future__ import annotations

import threading
import time
from pathlib import Path

from roadest_can.gateway.config import load_gateway_config
from roadest_can.gateway.daemon import GatewayDaemon

CONFIG = """\
bus: {{interface: virtual, channel: reload-rate}}
loop: {{rate_hz: {rate}, stats_interval_s: 0}}
state: {{file: null, status_file: {status}}}
"""


def test_a_reloaded_loop_rate_is_the_rate_the_loop_runs_at(tmp_path: Path) -> None:
    path = tmp_path / "gateway.yaml"
    path.write_text(CONFIG.format(rate=200, status=tmp_path / "s.json"))
    daemon = GatewayDaemon(load_gateway_config(path), path, max_runtime_s=20.0)
    loop = threading.Thread(target=daemon.run, daemon=True)
    loop.start()
    try:
        deadline = time.monotonic() + 10.0
        while daemon.scheduler is None or daemon.scheduler.stats.ticks < 5:
            assert time.monotonic() < deadline, "the loop did not start"
            time.sleep(0.01)
        first = daemon.scheduler
        path.write_text(CONFIG.format(rate=50, status=tmp_path / "s.json"))
        daemon._reload_requested = True  # what SIGHUP sets; the loop reloads at its next tick
        while daemon.scheduler is first or daemon.scheduler.stats.ticks < 3:
            assert time.monotonic() < deadline, "the reloaded loop does not tick"
            time.sleep(0.01)
        assert daemon.scheduler.period_s == 1.0 / 50
        ticks_of_first = first.stats.ticks
        time.sleep(0.1)
        assert first.stats.ticks == ticks_of_first  # the old schedule no longer runs
    finally:
        daemon.stop_requested.set()
        loop.join(5.0)
    assert not loop.is_alive()
