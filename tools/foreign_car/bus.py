"""The car's frames in the 2019 RAV4 DBC's layout (cantools), and the truth, as a candump log.

* WHEEL_SPEEDS 0xAA, 80 Hz: each wheel's speed averaged over the frame period (the angle
  turned since the last frame, as a tooth-period sensor measures), with the ABS's nominal
  radius, noise, 0.01 km/h;
* KINEMATICS 0x24, 80 Hz: ACCEL_X, the accelerometer (pitching with the body, 20 Hz low pass,
  bias, noise); a Toyota sum checksum in byte 7;
* BRAKE_MODULE 0x226, 40 Hz: BRAKE_PRESSED (the pedal), BRAKE_PRESSURE (master bar);
* SPEED 0xB4, 33.3 Hz: the mean wheel speed, ENCODER a counter, CHECKSUM (Toyota sum);
* ENG2F41 0x77, 50 Hz: FDRV, the engine's force at the wheels with a gain and a bias error;
  ENG2F41S (sum);
* SimTruth 0x7F0, SimTruthCar 0x7F1, SimTruthTyre 0x7F2, 100 Hz: the truth in
  dbc/roadest.dbc's layout, AUTOSAR E2E Profile 2 (cantools' CRC).

Every stream has its own phase (from the seed) and a jitter of up to 0.3 ms.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import cantools
import numpy as np
from cantools.autosar.end_to_end import compute_profile2_crc

from foreign_car.car import CarParams, State

ROOT = Path(__file__).resolve().parents[2]
RAV4_DBC = ROOT / "dbc" / "vehicles" / "toyota_nodsu_pt_generated.dbc"
ROADEST_DBC = ROOT / "dbc" / "roadest.dbc"

#: road classes by the thresholds of roadest_can/vehicle/road_class.py (restated: the check
#: must not import the code it checks): DRY >= 0.8 > WET >= 0.5 > SNOW >= 0.25 > ICE
CLASS_BOUNDS = ((0.8, 0), (0.5, 1), (0.25, 2))
CLASS_NAMES = ("DRY", "WET", "SNOW", "ICE")


def road_class(mu_max: float) -> int:
    for bound, code in CLASS_BOUNDS:
        if mu_max >= bound:
            return code
    return 3


def toyota_checksum(frame_id: int, data: bytes, index: int) -> int:
    """Toyota's sum: length + the id's bytes + every byte but the checksum's, modulo 256."""
    total = len(data) + (frame_id & 0xFF) + (frame_id >> 8)
    total += sum(b for k, b in enumerate(data) if k != index)
    return total & 0xFF


def _quantised(value: float, scale: float, offset: float) -> float:
    return round((value - offset) / scale) * scale + offset


@dataclass
class Stream:
    name: str
    period_s: float
    next_s: float


@dataclass
class TruthSample:
    t_s: float
    road_class: int
    mu_max: float
    v_m_s: float
    excited: bool


@dataclass
class BusWriter:
    """Collects the frames of a run as candump lines (``emit`` is the car's callback)."""

    params: CarParams
    rng: np.random.Generator
    lines: list[tuple[float, str]] = field(default_factory=list)
    truth: list[TruthSample] = field(default_factory=list)

    def __post_init__(self) -> None:
        self.rav4 = cantools.database.load_file(str(RAV4_DBC), strict=False)
        self.roadest = cantools.database.load_file(str(ROADEST_DBC))
        periods = {"WHEEL_SPEEDS": 0.0125, "KINEMATICS": 0.0125, "BRAKE_MODULE": 0.025,
                   "SPEED": 0.03, "ENG2F41": 0.02, "SimTruth": 0.01, "SimTruthCar": 0.01,
                   "SimTruthTyre": 0.01}  # fmt: skip
        self.streams = [Stream(n, p, float(self.rng.uniform(0.0, p))) for n, p in periods.items()]
        self.counters = dict.fromkeys(periods, 0)
        self._last_angle: list[float] | None = None
        self._last_wheel_t = 0.0

    def emit(self, s: State) -> None:
        for stream in self.streams:
            while stream.next_s <= s.t_s:
                t = stream.next_s + float(self.rng.uniform(0.0, 3e-4))
                frame_id, data = self._frame(stream.name, s)
                self.lines.append((t, f"({t:.6f}) can0 {frame_id:03X}#{data.hex().upper()}"))
                self.counters[stream.name] += 1
                stream.next_s += stream.period_s

    def _encode(
        self, db: cantools.database.Database, name: str, values: dict[str, float]
    ) -> tuple[int, bytearray]:
        message = db.get_message_by_name(name)
        full: dict[str, float] = {}
        for sig in message.signals:
            value = values.get(sig.name, 0.0)
            full[sig.name] = _quantised(value, sig.scale, sig.offset)
        return message.frame_id, bytearray(message.encode(full, scaling=True, strict=False))

    def _frame(self, name: str, s: State) -> tuple[int, bytes]:
        p = self.params
        if name == "WHEEL_SPEEDS":
            values: dict[str, float] = {}
            dt = s.t_s - self._last_wheel_t
            for i, wheel in enumerate(("FL", "FR", "RL", "RR")):
                if self._last_angle is None or dt <= 0:
                    speed = s.omega_rad_s[i] * p.abs_radius_m
                else:
                    speed = (s.angle_rad[i] - self._last_angle[i]) / dt * p.abs_radius_m
                kmh = speed * 3.6 + float(self.rng.normal(0.0, p.wheel_noise_kmh))
                values[f"WHEEL_SPEED_{wheel}"] = kmh
            self._last_angle, self._last_wheel_t = list(s.angle_rad), s.t_s
            frame_id, data = self._encode(self.rav4, name, values)
            return frame_id, bytes(data)
        if name == "KINEMATICS":
            accel = s.accel_meas_m_s2 + float(self.rng.normal(0.0, p.accel_noise_m_s2))
            frame_id, data = self._encode(self.rav4, name, {"ACCEL_X": accel, "YAW_RATE": 0.0})
            data[7] = toyota_checksum(frame_id, bytes(data), 7)
            return frame_id, bytes(data)
        if name == "BRAKE_MODULE":
            values = {"BRAKE_PRESSED": float(s.pedal), "BRAKE_PRESSURE": min(s.master_bar, 511.0)}
            frame_id, data = self._encode(self.rav4, name, values)
            return frame_id, bytes(data)
        if name == "SPEED":
            mean = sum(s.omega_rad_s) / 4.0 * p.abs_radius_m * 3.6
            values = {"SPEED": mean, "ENCODER": float(self.counters[name] % 256)}
            frame_id, data = self._encode(self.rav4, name, values)
            data[7] = toyota_checksum(frame_id, bytes(data), 7)
            return frame_id, bytes(data)
        if name == "ENG2F41":
            fdrv = s.engine_force_n * p.fdrv_gain + p.fdrv_bias_n
            frame_id, data = self._encode(self.rav4, name, {"FDRV": fdrv})
            data[5] = toyota_checksum(frame_id, bytes(data), 5)
            return frame_id, bytes(data)
        counter = float(self.counters[name] % 16)
        if name == "SimTruth":  # theta = mu_s / mu_max with the profile's mu_s 1.0 (to 6.5)
            values = {"counter": counter, "theta": min(1.0 / s.mu_front, 6.5), "v": s.v_m_s}
        elif name == "SimTruthCar":
            code = road_class(s.mu_front)
            self.truth.append(TruthSample(s.t_s, code, s.mu_front, s.v_m_s, s.excited))
            values = {"counter": counter, "road_class": float(code),
                      "theta_front": 1.0 / s.mu_front, "theta_rear": 1.0 / s.mu_rear,
                      "v_fine": s.v_m_s, "abs_active": float(s.abs_active),
                      "tcs_active": float(s.tcs_active), "braking": float(s.pedal)}  # fmt: skip
        else:
            fz = sum(s.fz_n) if s.master_bar > 0.5 else s.fz_n[0] + s.fz_n[1]
            fx = sum(s.fx_n) if s.master_bar > 0.5 else s.fx_n[0] + s.fx_n[1]
            values = {"counter": counter, "mu_used": min(abs(fx) / fz, 2.0),
                      **{f"slip_{w}": max(-1.0, min(1.0, s.slip[i]))
                         for i, w in enumerate(("fl", "fr", "rl", "rr"))},
                      "excited": float(s.excited)}  # fmt: skip
        frame_id, data = self._encode(self.roadest, name, values)
        data[0] = compute_profile2_crc(bytes(data), frame_id & 0xFF) or 0
        return frame_id, bytes(data)

    def write(self, path: Path) -> None:
        self.lines.sort(key=lambda pair: pair[0])
        path.write_text("".join(line + "\n" for _, line in self.lines))
