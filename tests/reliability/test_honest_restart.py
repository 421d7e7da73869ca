"""Honest restart after an outage: CONVERGING (not OK) and theta held until the filter has
converged again; never an "OK" theta driven by states predicted without the input.

Drops and CRC bursts of both inputs, of every length from 0.1 to 1 s, in the paper scenario on
snow (from 8 s on: theta settles at 1.67 by 9 s), replayed through the gateway core.
"""

from __future__ import annotations

import csv
from pathlib import Path

import can
import pytest

from roadest_can.ecu.player import write_log
from roadest_can.ecu.traffic import TrafficConfig, generate
from roadest_can.physics.params import load_vehicle_params
from roadest_can.physics.scenario import load_scenario
from roadest_can.replay import replay

START_S = 1000.0
OUTAGE_AT_S = 8.0  # s into the scenario
INPUT_IDS = (0x100, 0x101)
#: s; theta stays held at least this long after the inputs return (the estimator's reset hold,
#: 0.3 s, shortened to the outage's length for outages shorter than that)
HOLD_S = 0.3
#: largest |theta - truth| of an OK estimate in the 2 s after the outage (the filter's own error
#: here without an outage is about half of it). The core without the restart rule fails this
#: test: after outages of 0.1-0.4 s its first estimates were already OK.
OK_ERROR_BOUND = 0.15
LENGTHS_S = [round(0.1 * k, 1) for k in range(1, 11)]


@pytest.fixture(scope="module")
def frames() -> list[can.Message]:
    traffic = TrafficConfig(start_time_s=START_S)
    return list(generate(load_scenario("paper"), load_vehicle_params(), traffic))


@pytest.fixture(scope="module")
def frames_100hz() -> list[can.Message]:
    """The inputs at 100 Hz, as production buses send wheel speeds."""
    traffic = TrafficConfig(input_rate_hz=100.0, start_time_s=START_S)
    return list(generate(load_scenario("paper"), load_vehicle_params(), traffic))


def _with_outage(frames: list[can.Message], length_s: float, kind: str) -> list[can.Message]:
    begin, end = START_S + OUTAGE_AT_S, START_S + OUTAGE_AT_S + length_s
    out = []
    for msg in frames:
        if msg.arbitration_id in INPUT_IDS and begin <= msg.timestamp < end:
            if kind == "drop":
                continue
            data = bytearray(msg.data)
            data[0] ^= 0x5A  # the CRC no longer matches
            msg = can.Message(timestamp=msg.timestamp, arbitration_id=msg.arbitration_id,
                              data=data, is_extended_id=False, channel=msg.channel)  # fmt: skip
        out.append(msg)
    return out


@pytest.mark.parametrize("kind", ["drop", "crc"])
@pytest.mark.parametrize("length_s", LENGTHS_S)
def test_outage_restart_is_honest(tmp_path: Path, frames, config, kind, length_s) -> None:
    _check_restart(tmp_path, frames, config, kind, length_s, period_s=0.001)


@pytest.mark.parametrize("length_s", [0.2, 0.5, 1.0])
def test_outage_restart_is_honest_at_100_hz(tmp_path: Path, frames_100hz, config, length_s):
    _check_restart(tmp_path, frames_100hz, config, "crc", length_s, period_s=0.01)


def _check_restart(
    tmp_path: Path, frames, config, kind: str, length_s: float, period_s: float
) -> None:
    """Not OK from the input's timeout (10 periods) into the outage until the filter has
    converged again, theta held all that time, converged within 1 s, then close to the truth."""
    log = tmp_path / "outage.log"
    write_log(_with_outage(frames, length_s, kind), log)
    est_csv = tmp_path / "est.csv"
    report = replay(log, tmp_path / "out.log", config, csv_path=est_csv)
    if kind == "crc":
        assert report.rejected["crc_mismatch"] > 0
    with est_csv.open() as f:
        rows = [(float(r["t_s"]) - START_S, float(r["theta"]), r["status"]) for r in
                csv.DictReader(f)]  # fmt: skip
    scenario = load_scenario("paper")
    back_s = OUTAGE_AT_S + length_s
    stale_s = OUTAGE_AT_S + 10 * period_s + 0.01  # fresh until its timeout: then SENSOR_TIMEOUT
    during = [r for r in rows if stale_s <= r[0] < back_s + min(length_s, HOLD_S)]
    assert during and all(status != "OK" for _, _, status in during), during[:3]
    first_ok = next(r for r in rows if r[0] >= back_s and r[2] == "OK")
    assert first_ok[0] - back_s < 1.0  # converged again, not stuck
    held = [theta for t, theta, _ in rows if stale_s <= t < first_ok[0]]
    assert max(held) - min(held) < 1e-6  # theta held, not driven by stale states
    after = [(t, theta) for t, theta, s in rows if back_s <= t < back_s + 2.0 and s == "OK"]
    worst = max(abs(theta - scenario.theta_at(t)) for t, theta in after)
    assert worst < OK_ERROR_BOUND, worst
