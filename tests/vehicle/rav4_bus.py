"""Frames of the 2019 RAV4's bus (the shared opendbc DBC) from a simulated drive, for tests."""

from __future__ import annotations

from collections.abc import Iterator

import can
from cantools.database import Database

from roadest_can.experiments.car_drive import DriveSample
from roadest_can.protocol.checksum import make_checksum
from roadest_can.protocol.dbc import load_dbc
from roadest_can.resources import data_root
from roadest_can.vehicle.profile import Wheel

DBC = data_root() / "dbc" / "vehicles" / "toyota_nodsu_pt_generated.dbc"
MAP = data_root() / "configs" / "signal_maps" / "toyota_rav4_2019.yaml"
NAMES = {Wheel.FL: "FL", Wheel.FR: "FR", Wheel.RL: "RL", Wheel.RR: "RR"}


def rav4_db() -> Database:
    return load_dbc(DBC, strict=False)


class Rav4Bus:
    """Encodes drive samples as WHEEL_SPEEDS, KINEMATICS, BRAKE_MODULE and SPEED frames."""

    def __init__(self) -> None:
        self.db = rav4_db()
        speed = self.db.get_message_by_name("SPEED")
        self._speed_sum = make_checksum("sum", speed.get_signal_by_name("CHECKSUM"), 8)

    def encode(self, name: str, t_s: float, values: dict[str, float]) -> can.Message:
        message = self.db.get_message_by_name(name)
        full = {s.name: 0 for s in message.signals}
        full.update(values)
        data = bytearray(message.encode(full, strict=False))
        if name == "SPEED":
            data[7] = self._speed_sum(message.frame_id, bytes(data))
        return can.Message(timestamp=t_s, arbitration_id=message.frame_id,
                           is_extended_id=False, data=bytes(data))  # fmt: skip

    def frames(
        self,
        sample: DriveSample,
        faults: frozenset[Wheel] = frozenset(),
        accel_m_s2: float | None = None,
        brake_pressed: bool | None = None,
    ) -> Iterator[can.Message]:
        t = sample.t_s
        wheels: dict[str, float] = {}
        for wheel, name in NAMES.items():
            wheels[f"WHEEL_SPEED_{name}"] = round(sample.wheels_m_s[wheel] * 3.6, 2)
            wheels[f"WHEEL_SPEED_{name}_FAULT"] = 1 if wheel in faults else 0
        yield self.encode("WHEEL_SPEEDS", t, wheels)
        accel = sample.accel_m_s2 if accel_m_s2 is None else accel_m_s2
        yield self.encode("KINEMATICS", t + 1e-4, {"ACCEL_X": accel})
        pressed = sample.brake_pressed if brake_pressed is None else brake_pressed
        yield self.encode("BRAKE_MODULE", t + 2e-4, {"BRAKE_PRESSED": int(pressed)})
        yield self.encode("SPEED", t + 3e-4, {"SPEED": round(sample.v_m_s * 3.6, 2)})
