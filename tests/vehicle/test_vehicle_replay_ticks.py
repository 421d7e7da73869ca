"""Replay leaves out the vehicle core's ticks that can do nothing (``VehicleCore.quiet_until``):
its output must be the output of the plain loop that runs every tick."""

from __future__ import annotations

import logging
from pathlib import Path

import pytest
from rav4_bus import MAP

from roadest_can.canlog import CandumpWriter, iter_log
from roadest_can.frame import Frame
from roadest_can.gateway.assembly import build_core
from roadest_can.gateway.config import GatewayConfig, load_gateway_config
from roadest_can.gateway.daemon import apply_vehicle_flags
from roadest_can.replay import replay
from roadest_can.resources import data_root

LOG = data_root() / "data" / "rav4_2019" / "2020-02-03-14-31-11_rav4_2019.candump.log"
SECONDS = 12.0


def _every_tick(frames: list[Frame], config: GatewayConfig) -> list[tuple[float, int, bytes]]:
    """The reference: ticks on the grid t0 + k / rate, each seeing the frames stamped before
    it, every tick run (the loop replay had before ticks were left out)."""
    core = build_core(config)
    period = 1.0 / config.loop.rate_hz
    out: list[tuple[float, int, bytes]] = []
    t0 = frames[0].timestamp
    k = 1
    for frame in frames:
        while (tick := t0 + k * period) < frame.timestamp:
            out += [(m.timestamp, m.arbitration_id, bytes(m.data)) for m in core.tick(tick)]
            k += 1
        core.on_frame(frame)
    out += [(m.timestamp, m.arbitration_id, bytes(m.data)) for m in core.tick(t0 + k * period)]
    return out


def _log_with_late_frames(tmp_path: Path, every: int) -> tuple[Path, list[Frame]]:
    """The first SECONDS of the shared recording with, every ``every`` frames, one frame stamped
    3 ms before the frame ahead of it (out of order, within replay's step-back tolerance)."""
    frames = []
    for k, frame in enumerate(iter_log(LOG)):
        if frames and frame.timestamp - frames[0].timestamp > SECONDS:
            break
        if every and k % every == every - 1 and frames:
            frame.timestamp = frames[-1].timestamp - 0.003
        frames.append(frame)
    path = tmp_path / "late.log"
    with CandumpWriter(path, "can0") as writer:
        for frame in frames:
            writer.write(frame)
    return path, list(iter_log(path))


@pytest.mark.parametrize("every", [0, 7, 97])
def test_replay_equals_the_loop_that_runs_every_tick(tmp_path: Path, every: int) -> None:
    logging.disable(logging.WARNING)  # the recording's rate-limited input warnings
    try:
        config = apply_vehicle_flags(load_gateway_config(), "compact_suv", str(MAP))
        log, frames = _log_with_late_frames(tmp_path, every)
        if every:
            assert any(b.timestamp < a.timestamp for a, b in zip(frames, frames[1:], strict=False))
        report = replay(log, tmp_path / "out.log", config)
        got = [
            (f.timestamp, f.arbitration_id, bytes(f.data)) for f in iter_log(tmp_path / "out.log")
        ]
        ids = {int(f["can_id"]) for f in build_core(config).gate.can_filters()}
        want = _every_tick([f for f in frames if f.arbitration_id in ids], config)
    finally:
        logging.disable(logging.NOTSET)
    assert report.segments == 1 and report.frames_out == len(want) > 1000
    # timestamps are written with 6 decimals
    assert [(round(t, 6), i, d) for t, i, d in got] == [(round(t, 6), i, d) for t, i, d in want]
