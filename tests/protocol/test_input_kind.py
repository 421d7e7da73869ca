"""Input kinds are one enum from the signal map to the samples: members, not strings."""

from __future__ import annotations

from roadest_can.protocol import Encoder, InputGate, InputKind, load_signal_map, signal_map_gate
from roadest_can.resources import data_root


def test_the_gate_hands_on_members(gate: InputGate, encoder: Encoder) -> None:
    omega = gate.process(encoder.wheel_speed(0.0, 10.0))
    torque = gate.process(encoder.wheel_torque(0.0, 1.0))
    assert omega is not None and omega.kind is InputKind.OMEGA
    assert torque is not None and torque.kind is InputKind.TORQUE
    assert gate.kinds == (InputKind.OMEGA, InputKind.TORQUE)


def test_a_signal_map_names_its_kinds_once() -> None:
    path = data_root() / "configs" / "signal_maps" / "toyota_like.yaml"
    signal_map = load_signal_map(path)
    assert signal_map.omega.kind is InputKind.OMEGA
    assert all(type(k) is InputKind for k in signal_map_gate(signal_map).kinds)


def test_a_kind_formats_as_its_map_key() -> None:
    assert f"{InputKind.ACCEL_X}={1.5}" == "accel_x=1.5"
    assert InputKind.WHEEL_RL.map_key == "wheel_speeds.rl"
    assert InputKind.TORQUE.map_key == "torque"
    assert InputKind.WHEEL_FR.is_wheel and not InputKind.VEHICLE_SPEED.is_wheel
