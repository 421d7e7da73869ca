"""Fixtures of the protocol tests: the gate, the encoder, and frames of a production-style DBC."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import can
import cantools
import pytest
from cantools.database import Database

from roadest_can.protocol import Encoder, InputGate, roadest_gate
from roadest_can.protocol.checksum import make_checksum

DATA = Path(__file__).parent / "data"


@pytest.fixture
def encoder() -> Encoder:
    return Encoder()


@pytest.fixture
def gate() -> InputGate:
    return roadest_gate()


@dataclass
class ProductionCar:
    """Sends the frames of ``data/production_style.dbc`` as its ECUs would."""

    db: Database
    counters: dict[str, int] = field(default_factory=dict)

    def frame(
        self, name: str, t_s: float, values: dict[str, float], **flags: object
    ) -> can.Message:
        message = self.db.get_message_by_name(name)
        names = {s.name for s in message.signals}
        full = {s.name: 0 for s in message.signals if s.name not in ("COUNTER", "CHECKSUM")}
        full.update({k: (v if k in names else 0) for k, v in values.items()})
        for sig in message.signals:  # offsets: a zero physical value may be out of range
            if sig.name in full and sig.minimum is not None and full[sig.name] < sig.minimum:
                full[sig.name] = sig.minimum
        if "COUNTER" in names:
            full["COUNTER"] = self.counters.get(name, 0)
            self.counters[name] = (full["COUNTER"] + 1) % 16
        if "CHECKSUM" in names:
            full["CHECKSUM"] = 0
        data = bytearray(message.encode(full, strict=True))
        if "CHECKSUM" in names:
            signal = message.get_signal_by_name("CHECKSUM")
            value = make_checksum("sum", signal, message.length)(message.frame_id, bytes(data))
            full["CHECKSUM"] = value
            data = bytearray(message.encode(full, strict=True))
        return can.Message(
            timestamp=t_s,
            arbitration_id=message.frame_id,
            is_extended_id=message.is_extended_frame,
            data=data,
            **flags,
        )

    def wheel_speeds(self, t_s: float, kmh: tuple[float, float, float, float]) -> can.Message:
        fr, fl, rr, rl = kmh
        values = {"WHEEL_SPEED_FR": fr, "WHEEL_SPEED_FL": fl, "WHEEL_SPEED_RR": rr}
        values["WHEEL_SPEED_RL"] = rl
        return self.frame("WHEEL_SPEEDS", t_s, values)

    def drivetrain(self, t_s: float, engine_torque_nm: float) -> can.Message:
        return self.frame("DRIVETRAIN", t_s, {"ENGINE_TORQUE": engine_torque_nm, "GEAR": 3})


@pytest.fixture
def car() -> ProductionCar:
    return ProductionCar(cantools.database.load_file(DATA / "production_style.dbc", strict=True))
