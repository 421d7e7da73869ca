"""Vehicle signal maps: per-wheel inputs, units, ranges, per-message rules, errors by key."""

from __future__ import annotations

from pathlib import Path

import pytest
import yaml
from rav4_bus import MAP

from roadest_can.errors import ConfigError
from roadest_can.protocol.kinds import WHEEL_KINDS, InputKind
from roadest_can.protocol.signal_map import (
    VehicleSignalMap,
    load_any_signal_map,
    load_signal_map,
)
from roadest_can.resources import data_root


def test_rav4_map_has_the_inputs_of_the_car() -> None:
    m = load_any_signal_map(MAP)
    assert isinstance(m, VehicleSignalMap)
    assert m.wheel_kinds() == WHEEL_KINDS
    assert all(type(k) is InputKind for k in m.kinds())
    assert set(m.kinds()) >= {
        InputKind.ACCEL_X,
        InputKind.BRAKE_PRESSED,
        InputKind.BRAKE_PRESSURE,
        InputKind.VEHICLE_SPEED,
    }
    fl = m.get(InputKind.WHEEL_FL)
    assert fl is not None and fl.factor_to_si == pytest.approx(1 / 3.6)
    assert fl.fault_signal == "WHEEL_SPEED_FL_FAULT"
    accel = m.get(InputKind.ACCEL_X)
    assert accel is not None and (accel.low, accel.high) == (-15.0, 15.0)  # not the raw [0|65535]
    assert m.vehicle == "compact_suv"


def test_one_wheel_map_still_loads_and_refuses_a_vehicle_map() -> None:
    one = data_root() / "configs" / "signal_maps" / "toyota_like.yaml"
    assert not isinstance(load_any_signal_map(one), VehicleSignalMap)
    load_signal_map(one)
    with pytest.raises(ConfigError):
        load_signal_map(MAP)


def _variant(tmp_path: Path, change: dict[str, object]) -> Path:
    data = yaml.safe_load(MAP.read_text())
    data["dbc"] = str(MAP.parent / data["dbc"])
    for key, value in change.items():
        node = data
        *path, last = key.split(".")
        for part in path:
            node = node[part]
        if value is None:
            del node[last]
        else:
            node[last] = value
    out = tmp_path / "map.yaml"
    out.write_text(yaml.safe_dump(data))
    return out


@pytest.mark.parametrize(
    ("change", "key"),
    [
        ({"wheel_speeds.fl.unit": "furlong/fortnight"}, "wheel_speeds.fl.unit"),
        ({"wheel_speeds.fl.signal": "NOPE"}, "wheel_speeds.fl.signal"),
        ({"wheel_speeds.fl.fault_signal": "NOPE"}, "wheel_speeds.fl.fault_signal"),
        ({"wheel_speeds.fr.period_s": 0.02}, "wheel_speeds.fr"),
        ({"accel_x.range": [5, 1]}, "accel_x.range"),
        ({"accel_x.bogus": 1}, "accel_x.bogus"),
        ({"brake_pressure.gain": -1}, "brake_pressure.gain"),
        (
            {"drive_torque": {"message": "KINEMATICS", "signal": "ACCEL_Y", "unit": "N m"}},
            "drive_torque.gear_ratio",
        ),
        ({"wheel_speeds": {}}, "wheel_speeds"),
    ],
)
def test_errors_name_the_key(tmp_path: Path, change: dict[str, object], key: str) -> None:
    path = _variant(tmp_path, change)
    with pytest.raises(ConfigError) as info:
        load_any_signal_map(path)
    assert info.value.source == str(path)
    assert info.value.item.startswith(key), info.value


def test_wheels_are_optional(tmp_path: Path) -> None:
    m = load_any_signal_map(_variant(tmp_path, {"wheel_speeds.rr": None, "brake_pressure": None}))
    assert isinstance(m, VehicleSignalMap)
    assert m.wheel_kinds() == ("wheel_fl", "wheel_fr", "wheel_rl")
    assert m.get("brake_pressure") is None


def test_drive_torque_with_gear_signal(tmp_path: Path) -> None:
    torque = {"message": "GEAR_PACKET_HYBRID", "signal": "FDRVREAL", "unit": "N m",
              "gear_signal": "UNKNOWN", "gear_ratios": {1: 12.0, 2: 7.5}}  # fmt: skip
    m = load_any_signal_map(_variant(tmp_path, {"drive_torque": torque}))
    assert isinstance(m, VehicleSignalMap)
    spec = m.get("drive_torque")
    assert spec is not None and spec.gear_ratios == ((1, 12.0), (2, 7.5))
