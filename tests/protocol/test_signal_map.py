"""Signal maps: a production-style DBC (four wheels, km/h, big-endian, offset, 80 Hz), busy bus."""

from __future__ import annotations

import math

import can
import numpy as np
import pytest
import yaml
from conftest import DATA  # noqa: I001  (the test directory is on sys.path)

from roadest_can.errors import ConfigError
from roadest_can.protocol import InputState, RejectReason, Status, load_signal_map, signal_map_gate
from roadest_can.resources import config_path

RADIUS_M = 0.3


def busy_traffic(rng: np.random.Generator, t_s: float) -> list[can.Message]:
    """Frames of other ECUs: foreign ids, the input ids as extended ids, FD and remote frames."""
    out = []
    for _ in range(int(rng.integers(3, 8))):
        frame_id = int(rng.integers(0, 0x800))
        if frame_id in (0xAA, 0x2C1):
            frame_id += 1
        out.append(
            can.Message(
                timestamp=t_s, arbitration_id=frame_id, is_extended_id=False, data=rng.bytes(8)
            )
        )
    out.append(
        can.Message(timestamp=t_s, arbitration_id=0xAA, is_extended_id=True, data=rng.bytes(8))
    )
    out.append(
        can.Message(
            timestamp=t_s,
            arbitration_id=0x18DAF110,
            is_extended_id=True,
            is_fd=True,
            data=rng.bytes(32),
        )
    )
    out.append(
        can.Message(
            timestamp=t_s, arbitration_id=0x7DF, is_extended_id=False, is_remote_frame=True, dlc=8
        )
    )
    return out


def test_production_dbc_on_a_busy_bus(car) -> None:
    gate = signal_map_gate(load_signal_map(DATA / "production_style.yaml"))
    rng = np.random.default_rng(42)
    omega, torque = [], []
    t = 0.0
    for i in range(400):  # 5 s: wheel speeds at 80 Hz, drivetrain at 50 Hz
        t = i / 80.0
        kmh = 50.0 + 0.01 * i
        for msg in [
            car.wheel_speeds(t, (kmh + 1, kmh + 1, kmh - 0.5, kmh + 0.5)),
            *busy_traffic(rng, t),
        ]:
            sample = gate.process(msg)
            if sample is not None:
                omega.append(sample)
        if i % 8 in (0, 3, 5, 6):  # 40 Hz
            engine_nm = 80.0 + i * 0.1
            sample = gate.process(car.drivetrain(t, engine_nm))
            assert sample is not None
            torque.append(sample)
    assert len(omega) == 400 and gate.rejected == 0 and gate.ignored > 400
    # mean of the rear wheels, km/h -> rad/s through the wheel radius; 0.01 km/h resolution
    expected = (50.0 + 0.01 * 399) / 3.6 / RADIUS_M
    assert omega[-1].kind == "omega" and omega[-1].value == pytest.approx(
        expected, abs=0.01 / 3.6 / 0.3
    )
    # engine torque x gear ratio 10 / 2 driven wheels
    assert torque[-1].value == pytest.approx(5.0 * engine_nm, abs=0.5 * 0.1 * 5)
    validity = gate.validity(t + 0.005)
    assert validity.status is Status.OK
    assert validity.omega.period_s == pytest.approx(1 / 80, rel=0.01)
    assert gate.validity(t + 0.2).omega.state is InputState.STALE  # 16 periods of silence


def test_foreign_checksum_and_counter_are_checked(car) -> None:
    gate = signal_map_gate(load_signal_map(DATA / "production_style.yaml"))
    assert gate.process(car.wheel_speeds(0.0, (50, 50, 50, 50))) is not None
    bad = car.wheel_speeds(0.0125, (50, 50, 50, 50))
    bad.data[2] ^= 0x01  # a wheel speed bit: the 4-bit sum no longer matches
    assert gate.process(bad) is None
    assert gate.rejections[RejectReason.CRC_MISMATCH] == 1
    repeat = car.wheel_speeds(0.025, (50, 50, 50, 50))
    assert gate.process(repeat) is not None  # counter 2 after 0: one lost frame is fine
    repeat.timestamp = 0.0375
    assert gate.process(repeat) is None
    assert gate.rejections[RejectReason.COUNTER_REPEATED] == 1


def test_example_config_without_torque_degrades(tmp_path) -> None:
    signal_map = load_signal_map(config_path("signal_maps/toyota_like.yaml"))
    gate = signal_map_gate(signal_map)
    message = signal_map.database.get_message_by_name("WHEEL_SPEEDS")
    values = {s.name: 36.0 for s in message.signals}
    for i in range(10):
        data = message.encode(values)
        sample = gate.process(
            can.Message(timestamp=i * 0.0125, arbitration_id=0xAA, is_extended_id=False, data=data)
        )
        assert sample is not None and sample.value == pytest.approx(10.0 / 0.31, abs=1e-3)
    validity = gate.validity(0.12)
    assert validity.torque.state is InputState.ABSENT and validity.omega.fresh
    assert validity.status is Status.DEGRADED
    assert gate.kinds == ("omega",)


def write_map(tmp_path, mutate) -> str:
    data = yaml.safe_load((DATA / "production_style.yaml").read_text())
    data["dbc"] = str(DATA / "production_style.dbc")
    mutate(data)
    path = tmp_path / "map.yaml"
    path.write_text(yaml.safe_dump(data))
    return str(path)


BROKEN = [
    (lambda d: d["omega"].update(message="WHEELS"), "omega.message", "no message 'WHEELS'"),
    (lambda d: d["omega"]["signals"].append("WHEEL_SPEED_XX"), "omega.signals[2]", "no signal"),
    (lambda d: d["omega"].update(unit="mph"), "omega.unit", "unknown 'mph'"),
    (lambda d: d.update(wheel_radius_m=-1), "wheel_radius_m", "positive"),
    (lambda d: d.pop("omega"), "omega", "missing"),
    (lambda d: d["torque"].update(gear_ratio=0), "torque.gear_ratio", "must not be 0"),
    (lambda d: d["omega"]["checksum"].update(algorithm="md5"), "omega.checksum.algorithm", "md5"),
    (
        lambda d: d["omega"].update(counter="WHEEL_SPEED_FR"),
        "omega.counter.signal",
        "unsigned integer",
    ),
    (
        lambda d: d["torque"].update(message="WHEEL_SPEEDS", signals=["WHEEL_SPEED_FR"]),
        "torque.message",
        "must differ",
    ),
    (lambda d: d["omega"].update(colour="red"), "omega.colour", "unknown key"),
]


@pytest.mark.parametrize(("mutate", "item", "problem"), BROKEN)
def test_broken_signal_map_names_file_item_problem(tmp_path, mutate, item, problem) -> None:
    path = write_map(tmp_path, mutate)
    with pytest.raises(ConfigError) as info:
        load_signal_map(path)
    assert info.value.source == path
    assert info.value.item == item
    assert problem in info.value.problem


def test_broken_yaml_and_missing_dbc(tmp_path) -> None:
    path = tmp_path / "bad.yaml"
    path.write_text("omega: [unclosed\n")
    with pytest.raises(ConfigError) as info:
        load_signal_map(path)
    assert info.value.source == str(path) and info.value.item.startswith("line ")
    with pytest.raises(ConfigError, match="nope.dbc: file: not found"):
        load_signal_map(write_map(tmp_path, lambda d: d.update(dbc="nope.dbc")))


def test_unit_conversions(tmp_path) -> None:
    for unit, value, expected in (
        ("m/s", 3.0, 10.0),
        ("rpm", 60.0, 2 * math.pi),
        ("rad/s", 7.0, 7.0),
    ):
        dbc = tmp_path / "u.dbc"
        dbc.write_text(
            'VERSION ""\nBS_:\nBU_: A\nBO_ 16 W: 2 A\n SG_ S : 0|16@1+ (0.01,0) [0|600] "" A\n'
        )
        path = tmp_path / f"{unit.replace('/', '_')}.yaml"
        path.write_text(
            yaml.safe_dump(
                {
                    "dbc": str(dbc),
                    "wheel_radius_m": RADIUS_M,
                    "omega": {"message": "W", "signal": "S", "unit": unit},
                }
            )
        )
        gate = signal_map_gate(load_signal_map(path))
        data = int(round(value / 0.01)).to_bytes(2, "little")
        sample = gate.process(can.Message(arbitration_id=16, is_extended_id=False, data=data))
        assert sample is not None and sample.value == pytest.approx(expected, rel=1e-9)
