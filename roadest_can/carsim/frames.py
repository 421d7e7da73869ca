"""The car's frames in the layout and quantisation of its own DBC, and the simulator's truth.

The car's messages come from ``dbc/vehicles/toyota_nodsu_pt_generated.dbc`` (encoded by
cantools, so the scale, offset, bit layout and rounding are the DBC's):

- ``WHEEL_SPEEDS`` 0xAA: four wheel speeds in km/h (0.01 km/h, offset -67.67): ``omega_i`` times
  the *nominal* radius (the ABS ECU does not know the real one) plus noise;
- ``KINEMATICS`` 0x24: ``ACCEL_X`` (0.03589 m/s^2) = ``v'`` + ``g sin(grade)`` + bias + noise,
  positive speeding up;
  yaw rate and lateral acceleration near zero (the car drives straight); the last byte carries
  the Toyota checksum (real frames have it though the DBC does not name it);
- ``BRAKE_MODULE`` 0x226: ``BRAKE_PRESSED`` and ``BRAKE_PRESSURE`` (master cylinder, 1 bar per
  count: the scale is this simulator's choice, the signal map's calibration gain converts);
- ``SPEED`` 0xB4: the mean of the wheel speeds (of those without a fault), km/h, with its Toyota
  checksum;
- ``ENG2F41`` 0x77 (where the scenario says the car has it): ``FDRV`` drive force at the wheels, N
  (2 N, signed), with ``drive_force_error``; Toyota checksum in the last byte.

The truth comes from ``dbc/roadest.dbc``: ``SimTruth`` 0x7F0 (theta under the front axle, v,
z of the front-left tyre), ``SimTruthCar`` 0x7F1 and ``SimTruthTyre`` 0x7F2, E2E protected.

Faults (the scenario's ``faults``) act here: a wheel's fault bit with its speed 0, a frozen wheel
speed, a stuck brake switch, an accelerometer offset, a message not sent (:meth:`dropped`).
"""

from __future__ import annotations

import functools
import math
from collections.abc import Callable

import numpy as np
from cantools.database import Database
from cantools.database.can.message import Message

from roadest_can.carsim.run import CarRun, Snapshot
from roadest_can.carsim.scenario import WHEEL_KEYS, Fault, FaultKind, Sensors
from roadest_can.protocol.codec import Encoder
from roadest_can.protocol.dbc import frame_id, load_dbc, roadest_db
from roadest_can.protocol.e2e import COUNTER_MODULUS, default_data_id, protect
from roadest_can.resources import dbc_path
from roadest_can.vehicle.profile import GRAVITY_M_S2

CAR_DBC = "vehicles/toyota_nodsu_pt_generated.dbc"
WHEEL_SPEEDS_ID = 0xAA
KINEMATICS_ID = 0x24
BRAKE_MODULE_ID = 0x226
SPEED_ID = 0xB4
ENG2F41_ID = 0x77
SIM_TRUTH_ID = frame_id("SimTruth")  # dbc/roadest.dbc
SIM_TRUTH_CAR_ID = frame_id("SimTruthCar")
SIM_TRUTH_TYRE_ID = frame_id("SimTruthTyre")
KMH_PER_M_S = 3.6
BRAKE_PRESSED_BAR = 2.0  #: bar, the pedal switch closes at about this master pressure


@functools.lru_cache(maxsize=2)
def car_db(name: str = CAR_DBC) -> Database:
    """The car's DBC (opendbc's generated Toyota file overlaps signals in PCS_HUD: not strict)."""
    return load_dbc(dbc_path(name), strict=False)


def toyota_checksum(frame_id: int, data: bytes | bytearray) -> int:
    """Toyota's 8-bit checksum of the last byte: length + id bytes + the other bytes, mod 256."""
    total = len(data) + (frame_id & 0xFF) + (frame_id >> 8)
    return (total + sum(data[:-1])) & 0xFF


def _with_checksum(frame_id: int, data: bytes) -> bytes:
    out = bytearray(data)
    out[-1] = toyota_checksum(frame_id, out)
    return bytes(out)


class CarFrames:
    """Payloads of one run's frames; sensor noise from the run's ``sensors`` generator."""

    def __init__(self, run: CarRun, rng: np.random.Generator) -> None:
        self.run = run
        self.sensors: Sensors = run.scenario.sensors
        self.rng = rng
        db = car_db()
        self._msg: dict[int, Message] = {
            i: db.get_message_by_frame_id(i)
            for i in (WHEEL_SPEEDS_ID, KINEMATICS_ID, BRAKE_MODULE_ID, SPEED_ID, ENG2F41_ID)
        }
        self._encoder = Encoder()  # SimTruth, as the one-wheel ECU sends it
        rdb = roadest_db()
        self._truth_msgs = {
            SIM_TRUTH_CAR_ID: rdb.get_message_by_frame_id(SIM_TRUTH_CAR_ID),
            SIM_TRUTH_TYRE_ID: rdb.get_message_by_frame_id(SIM_TRUTH_TYRE_ID),
        }
        self._truth_counter = {SIM_TRUTH_CAR_ID: 0, SIM_TRUTH_TYRE_ID: 0}
        self._speed_counter = 0
        self._last_kmh = [0.0] * 4
        self.faults = run.scenario.faults
        self._frozen_kmh: dict[int, float] = {}
        self._faulty: set[int] = set()
        self.builders: dict[int, Callable[[Snapshot], bytes]] = {
            WHEEL_SPEEDS_ID: self.wheel_speeds,
            KINEMATICS_ID: self.kinematics,
            BRAKE_MODULE_ID: self.brake_module,
            SPEED_ID: self.speed,
            ENG2F41_ID: self.drive_force,
            SIM_TRUTH_ID: self.sim_truth,
            SIM_TRUTH_CAR_ID: self.sim_truth_car,
            SIM_TRUTH_TYRE_ID: self.sim_truth_tyre,
        }

    def _faults(self, kind: FaultKind, t_s: float) -> list[Fault]:
        return [f for f in self.faults if f.kind == kind.value and f.active(t_s)]

    def dropped(self, frame_id: int, t_s: float) -> bool:
        """True while a ``drop`` fault silences this message."""
        name = self._msg[frame_id].name if frame_id in self._msg else None
        return any(f.message == name for f in self._faults(FaultKind.DROP, t_s))

    def _encode(self, frame_id: int, values: dict[str, float]) -> bytes:
        msg = self._msg[frame_id]
        full: dict[str, float] = {s.name: 0.0 for s in msg.signals}
        full.update(values)
        return bytes(msg.encode(full, scaling=True, padding=False, strict=False))

    # ---- the car's messages
    def wheel_speeds(self, snap: Snapshot) -> bytes:
        noise = self.sensors.wheel_speed_noise_kmh
        kmh = []
        for w, r in zip(snap.omega_rad_s, self.run.nominal_radius_m, strict=True):
            value = abs(w) * r * KMH_PER_M_S  # the sensor does not see the direction
            if noise:
                value += noise * float(self.rng.standard_normal())
            kmh.append(min(max(value, 0.0), 260.0))
        frozen = {
            WHEEL_KEYS.index(f.wheel or "") for f in self._faults(FaultKind.WHEEL_FROZEN, snap.t_s)
        }
        for i in list(self._frozen_kmh):
            if i not in frozen:
                del self._frozen_kmh[i]
        for i in frozen:
            kmh[i] = self._frozen_kmh.setdefault(i, self._last_kmh[i])
        faulty = {
            WHEEL_KEYS.index(f.wheel or "") for f in self._faults(FaultKind.WHEEL_FAULT, snap.t_s)
        }
        for i in faulty:
            kmh[i] = 0.0
        self._last_kmh = kmh
        self._faulty = faulty
        values: dict[str, float] = {}
        for i, key in enumerate(WHEEL_KEYS):
            values[f"WHEEL_SPEED_{key.upper()}"] = kmh[i]
            values[f"WHEEL_SPEED_{key.upper()}_FAULT"] = float(i in faulty)
        return self._encode(WHEEL_SPEEDS_ID, values)

    def kinematics(self, snap: Snapshot) -> bytes:
        s = self.sensors
        # the accelerometer measures specific force: v' plus the slope's share of gravity
        ax = snap.accel_m_s2 + GRAVITY_M_S2 * math.sin(snap.grade_rad) + s.accel_bias_m_s2
        ax += sum(f.value or 0.0 for f in self._faults(FaultKind.ACCEL_OFFSET, snap.t_s))
        if s.accel_noise_m_s2:
            ax += s.accel_noise_m_s2 * float(self.rng.standard_normal())
        ay = s.accel_noise_m_s2 * float(self.rng.standard_normal()) if s.accel_noise_m_s2 else 0.0
        data = self._encode(
            KINEMATICS_ID,
            {
                "ACCEL_X": min(max(ax, -18.3), 18.3),
                "ACCEL_Y": min(max(ay, -18.3), 18.3),
                "YAW_RATE": 0.0,
            },
        )
        return _with_checksum(KINEMATICS_ID, data)

    def brake_module(self, snap: Snapshot) -> bytes:
        bar = snap.actuation.master_bar
        pressed = snap.actuation.pedal_braking and bar >= BRAKE_PRESSED_BAR
        for fault in self._faults(FaultKind.BRAKE_STUCK, snap.t_s):
            pressed = bool(fault.value)
        return self._encode(
            BRAKE_MODULE_ID,
            {
                "BRAKE_PRESSURE": min(round(bar), 511),
                "BRAKE_POSITION": min(round(bar * 2.0), 511),
                "BRAKE_PRESSED": int(pressed),
            },
        )

    def speed(self, snap: Snapshot) -> bytes:
        good = [v for i, v in enumerate(self._last_kmh) if i not in self._faulty]
        kmh = sum(good) / len(good) if good else 0.0
        self._speed_counter = (self._speed_counter + 1) % 256
        data = self._encode(SPEED_ID, {"SPEED": min(kmh, 250.0), "ENCODER": self._speed_counter})
        return _with_checksum(SPEED_ID, data)

    def drive_force(self, snap: Snapshot) -> bytes:
        force = snap.actuation.drive_force_n * (1.0 + self.sensors.drive_force_error)
        force = min(max(force, -65000.0), 65000.0)
        data = self._encode(ENG2F41_ID, {"FDRV": force, "FDRVREAL": min(force, 40900.0)})
        return _with_checksum(ENG2F41_ID, data)

    # ---- the truth
    def sim_truth(self, snap: Snapshot) -> bytes:
        msg = self._encoder.sim_truth(0.0, snap.theta_front, max(snap.v_m_s, 0.0), snap.z_m[0])
        return bytes(msg.data)

    def _truth(self, frame_id: int, values: dict[str, float]) -> bytes:
        msg = self._truth_msgs[frame_id]
        counter = self._truth_counter[frame_id]
        values = dict(values, crc=0, counter=counter)
        payload = msg.encode(values, scaling=True, padding=False, strict=False)
        self._truth_counter[frame_id] = (counter + 1) % COUNTER_MODULUS
        return bytes(protect(payload, counter, default_data_id(frame_id)))

    def sim_truth_car(self, snap: Snapshot) -> bytes:
        a = snap.actuation
        return self._truth(
            SIM_TRUTH_CAR_ID,
            {
                "road_class": self.run.road_class(snap.theta_front).value,
                "theta_front": min(snap.theta_front, 16.0),
                "theta_rear": min(snap.theta_rear, 16.0),
                "v_fine": min(max(snap.v_m_s, 0.0), 131.0),
                "abs_active": int(a.abs_active),
                "tcs_active": int(a.tcs_active),
                "braking": int(a.pedal_braking),
            },
        )

    def sim_truth_tyre(self, snap: Snapshot) -> bytes:
        slips = [min(max(s, -1.0), 1.0) for s in snap.slip]
        mu = self.run.mu_used(snap)
        return self._truth(
            SIM_TRUTH_TYRE_ID,
            {
                "mu_used": min(mu, 2.0) if mu == mu else 0.0,
                "slip_fl": slips[0],
                "slip_fr": slips[1],
                "slip_rl": slips[2],
                "slip_rr": slips[3],
                "excited": int(self.run.excited(snap)),
            },
        )
