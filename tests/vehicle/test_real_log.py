"""The shared 2019 RAV4 recording through replay with compact_suv and the RAV4 map."""

from __future__ import annotations

import csv
import math
from pathlib import Path

from rav4_bus import MAP

from roadest_can.canlog import iter_log
from roadest_can.gateway.config import load_gateway_config
from roadest_can.gateway.daemon import apply_vehicle_flags
from roadest_can.protocol.signal_map import VehicleSignalMap, load_any_signal_map
from roadest_can.protocol.vehicle_gate import VehicleGate
from roadest_can.replay import replay
from roadest_can.resources import data_root

LOG = data_root() / "data" / "rav4_2019" / "2020-02-03-14-31-11_rav4_2019.candump.log"


def test_real_log(tmp_path: Path) -> None:
    config = apply_vehicle_flags(load_gateway_config(), "compact_suv", str(MAP))
    report = replay(LOG, tmp_path / "out.log", config, csv_path=tmp_path / "est.csv")
    assert report.accepted > 7000 and report.rejected.get("crc_mismatch", 0) == 0
    with (tmp_path / "est.csv").open() as f:
        rows = list(csv.DictReader(f))
    text = ("status", "road_class", "degraded")
    assert all(math.isfinite(float(x)) for r in rows for k, x in r.items() if k not in text)
    # no low-friction claim with status OK
    assert not [r for r in rows if r["status"] == "OK" and r["road_class"] != "DRY"]
    # v_est against the mean of the four wheel speeds, where a wheel frame is fresh
    smap = load_any_signal_map(MAP)
    assert isinstance(smap, VehicleSignalMap)
    gate = VehicleGate(smap, lambda kind: 0.353)
    wheel = []
    for frame in iter_log(LOG, None):
        sample = gate.process(frame)
        if sample is not None and len(sample.values) == 4 and "wheel_fl" in sample.values:
            wheel.append((sample.t_s, sum(sample.values.values()) / 4))
    rel = []
    k = 0
    for r in rows:
        t = float(r["t_s"])
        while k + 1 < len(wheel) and wheel[k + 1][0] <= t:
            k += 1
        t_w, mean = wheel[k]
        if 0 <= t - t_w < 0.02 and mean > 1.0:
            rel.append((float(r["v_est_m_s"]) - mean) / mean)
    assert len(rel) > 2000
    assert math.sqrt(sum(x * x for x in rel) / len(rel)) < 0.01


PARKED = data_root() / "data" / "rav4_2019" / "2020-03-02-12-54-30_rav4_2019_parked.candump.log"


def test_second_recording_of_a_parked_car(tmp_path: Path) -> None:
    """The same car, another day, standing still for 29 s (every wheel speed 0 km/h): no
    excitation at all, so never OK, theta held at its prior, v_est at rest, nothing rejected."""
    config = apply_vehicle_flags(load_gateway_config(), "compact_suv", str(MAP))
    report = replay(PARKED, tmp_path / "out.log", config, csv_path=tmp_path / "est.csv")
    assert report.accepted > 4000 and not any(report.rejected.values())
    with (tmp_path / "est.csv").open() as f:
        rows = list(csv.DictReader(f))
    assert len(rows) > 2500
    text = ("status", "road_class", "degraded")
    assert all(math.isfinite(float(x)) for r in rows for k, x in r.items() if k not in text)
    # LOW_EXCITATION throughout, once every input has arrived (the first estimate comes before
    # the first KINEMATICS frame: DEGRADED, "accel_x stale")
    t0 = float(rows[0]["t_s"])
    settled = [r for r in rows if float(r["t_s"]) - t0 > 0.1]
    assert {r["status"] for r in settled} == {"LOW_EXCITATION"}
    assert all(r["status"] != "OK" for r in rows)
    # the accelerometer's bias must not integrate into a speed: one ACCEL_X step (0.0359 m/s^2)
    # integrated over the 29 s would be about 1 m/s; 0.01 m/s is under four steps of the wheel
    # speeds' 0.01 km/h (0.0028 m/s), which read 0 throughout
    assert max(abs(float(r["v_est_m_s"])) for r in rows) < 0.01
