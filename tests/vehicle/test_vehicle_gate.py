"""The vehicle gate: one frame, several inputs; a bad signal drops only itself, counted."""

from __future__ import annotations

import math

import can
import pytest
from rav4_bus import MAP, Rav4Bus

from roadest_can.protocol.gate import RejectReason
from roadest_can.protocol.signal_map import VehicleSignalMap, load_any_signal_map
from roadest_can.protocol.vehicle_gate import VehicleGate


def _gate() -> VehicleGate:
    m = load_any_signal_map(MAP)
    assert isinstance(m, VehicleSignalMap)
    return VehicleGate(m, lambda kind: 0.353)


def _wheels(bus: Rav4Bus, t: float, kmh: float, fault: str | None = None) -> can.Message:
    values: dict[str, float] = {}
    for name in ("FL", "FR", "RL", "RR"):
        values[f"WHEEL_SPEED_{name}"] = kmh
        values[f"WHEEL_SPEED_{name}_FAULT"] = 1 if name == fault else 0
    return bus.encode("WHEEL_SPEEDS", t, values)


def test_four_wheels_from_one_frame_in_si() -> None:
    gate, bus = _gate(), Rav4Bus()
    sample = gate.process(_wheels(bus, 1.0, 36.0))
    assert sample is not None
    assert sample.values == {k: 10.0 for k in ("wheel_fl", "wheel_fr", "wheel_rl", "wheel_rr")}


def test_fault_bit_drops_that_wheel_only() -> None:
    gate, bus = _gate(), Rav4Bus()
    sample = gate.process(_wheels(bus, 1.0, 36.0, fault="RL"))
    assert sample is not None
    assert "wheel_rl" not in sample.values and len(sample.values) == 3
    assert sample.dropped == ("wheel_rl",)
    assert gate.rejections[RejectReason.WHEEL_FAULT] == 1
    assert gate.rejections_by_group()["value"] == 1


def test_implausible_acceleration_is_out_of_range() -> None:
    gate, bus = _gate(), Rav4Bus()
    sample = gate.process(bus.encode("KINEMATICS", 1.0, {"ACCEL_X": 17.0}))
    assert sample is not None and sample.values == {}
    assert gate.rejections[RejectReason.OUT_OF_RANGE] == 1
    ok = gate.process(bus.encode("KINEMATICS", 1.01, {"ACCEL_X": -3.0}))
    assert ok is not None and math.isclose(ok.values["accel_x"], -3.0, abs_tol=0.04)


def test_checksum_and_foreign_ids() -> None:
    gate, bus = _gate(), Rav4Bus()
    good = bus.encode("SPEED", 1.0, {"SPEED": 50.0})
    assert gate.process(good) is not None
    bad = bytearray(good.data)
    bad[7] ^= 0x01
    msg = can.Message(timestamp=1.01, arbitration_id=good.arbitration_id,
                      is_extended_id=False, data=bytes(bad))  # fmt: skip
    assert gate.process(msg) is None
    assert gate.rejections[RejectReason.CRC_MISMATCH] == 1
    foreign = can.Message(timestamp=1.02, arbitration_id=0x25, is_extended_id=False, data=b"\0" * 8)
    assert gate.process(foreign) is None and gate.ignored == 1


def test_short_frame_and_time_going_back_change_nothing() -> None:
    gate, bus = _gate(), Rav4Bus()
    assert gate.process(_wheels(bus, 2.0, 36.0)) is not None
    short = can.Message(timestamp=2.01, arbitration_id=0xAA, is_extended_id=False, data=b"\0" * 4)
    assert gate.process(short) is None
    assert gate.process(_wheels(bus, 1.99, 36.0)) is None
    assert gate.rejections[RejectReason.WRONG_DLC] == 1
    assert gate.rejections[RejectReason.TIMESTAMP] == 1
    assert gate.accepted == 1


def test_drive_torque_through_the_gear_signal(tmp_path) -> None:  # type: ignore[no-untyped-def]
    import yaml

    data = yaml.safe_load(MAP.read_text())
    data["dbc"] = str(MAP.parent / data["dbc"])
    data["drive_torque"] = {"message": "GEAR_PACKET_HYBRID", "signal": "FDRVREAL", "unit": "N m",
                            "gear_signal": "UNKNOWN", "gear_ratios": {1: 12.0, 2: 7.5},
                            "efficiency": 0.9}  # fmt: skip
    path = tmp_path / "map.yaml"
    path.write_text(yaml.safe_dump(data))
    m = load_any_signal_map(path)
    assert isinstance(m, VehicleSignalMap)
    gate, bus = VehicleGate(m, lambda kind: 0.353), Rav4Bus()
    in_gear = gate.process(bus.encode("GEAR_PACKET_HYBRID", 1.0, {"FDRVREAL": 100, "UNKNOWN": 2}))
    assert in_gear is not None
    assert in_gear.values["drive_torque"] == pytest.approx(100 * 7.5 * 0.9)
    neutral = gate.process(bus.encode("GEAR_PACKET_HYBRID", 1.1, {"FDRVREAL": 100, "UNKNOWN": 0}))
    assert neutral is not None and neutral.values["drive_torque"] == 0.0
