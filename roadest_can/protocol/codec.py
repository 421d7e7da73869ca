"""Encoding the messages of ``dbc/roadest.dbc`` with E2E protection, and decoding them back.

:class:`Encoder` is what senders use: the gateway (``RoadEstimate``, ``EstimatorStatus``) and the
virtual ECU (``WheelSpeed``, ``WheelTorque``, ``SimTruth``). Each message keeps its own 4-bit
counter (first frame 0) and gets its Profile 2 CRC from cantools. Gateway outputs are estimates:
a value outside its signal's range is saturated to the range (``saturated`` counts it); the ECU's
measured inputs are not saturated: an unrepresentable value raises :class:`InvalidInputError`.
NaN or inf always raises. :func:`decode_frame` decodes any message of the DBC and checks its E2E
protection.
"""

from __future__ import annotations

import functools
import math
import os
from collections.abc import Callable, Mapping
from dataclasses import dataclass

import can
from cantools.database import Database
from cantools.database.can.message import Message

from roadest_can.errors import FrameError, InvalidInputError
from roadest_can.protocol.dbc import roadest_db
from roadest_can.protocol.e2e import COUNTER_MODULUS, default_data_id, profile2_crc, protect
from roadest_can.protocol.layout import compile_encoder
from roadest_can.protocol.status import Status

MESSAGES = (
    "WheelSpeed",
    "WheelTorque",
    "RoadEstimate",
    "EstimatorStatus",
    "SimTruth",
    "RoadCondition",
)
#: EstimatorStatus counters are free-running modulo this
STATUS_COUNT_MODULUS = 256


@dataclass
class _Out:
    message: Message
    data_id: int
    ranges: dict[str, tuple[float, float]]
    #: values -> payload: the layout compiled from cantools' definitions (protocol.layout), else
    #: cantools' own ``encode(strict=True)``; values are range-checked before either
    encode: Callable[[Mapping[str, float]], bytes]
    frame_id: int = 0
    counter: int = 0


class Encoder:
    """Builds the frames of ``dbc/roadest.dbc``; times ``t_s`` (s) become ``Message.timestamp``."""

    def __init__(
        self,
        dbc: str | os.PathLike[str] | None = None,
        data_ids: Mapping[str, int] | None = None,
    ) -> None:
        db = roadest_db(dbc)
        data_ids = dict(data_ids or {})
        self._out: dict[str, _Out] = {}
        for name in MESSAGES:
            message = db.get_message_by_name(name)
            ranges = {
                s.name: (float(s.minimum), float(s.maximum))
                for s in message.signals
                if s.minimum is not None and s.maximum is not None
            }
            data_id = data_ids.get(name, default_data_id(message.frame_id))
            encode = compile_encoder(message) or functools.partial(
                message.encode, scaling=True, padding=False, strict=True
            )
            self._out[name] = _Out(message, data_id, ranges, encode, int(message.frame_id))
        #: values saturated to their signal range, by "Message.signal"
        self.saturated: dict[str, int] = {}

    def _frame(
        self, name: str, t_s: float, values: dict[str, float], saturate: bool
    ) -> can.Message:
        out = self._out[name]
        ranges = out.ranges
        for key, value in values.items():
            low, high = ranges[key]
            if low <= value <= high:  # the common case: finite and in range (NaN fails it)
                continue
            if not math.isfinite(value):
                raise InvalidInputError(f"{name}.{key} = {value} is not finite")
            if not saturate:
                raise InvalidInputError(f"{name}.{key} = {value} outside [{low}, {high}]")
            self.saturated[f"{name}.{key}"] = self.saturated.get(f"{name}.{key}", 0) + 1
            values[key] = min(max(value, low), high)
        counter = out.counter
        values["crc"] = 0
        values["counter"] = counter
        data = protect(out.encode(values), counter, out.data_id)
        out.counter = (counter + 1) % COUNTER_MODULUS
        return can.Message(
            timestamp=t_s, arbitration_id=out.frame_id, is_extended_id=False, data=data
        )

    # ---- virtual ECU
    def wheel_speed(self, t_s: float, omega_rad_s: float) -> can.Message:
        return self._frame("WheelSpeed", t_s, {"omega": omega_rad_s}, saturate=False)

    def wheel_torque(self, t_s: float, torque_nm: float) -> can.Message:
        return self._frame("WheelTorque", t_s, {"torque": torque_nm}, saturate=False)

    def sim_truth(self, t_s: float, theta: float, v_m_s: float, z_m: float) -> can.Message:
        return self._frame("SimTruth", t_s, {"theta": theta, "v": v_m_s, "z": z_m}, saturate=True)

    # ---- gateway
    def road_estimate(
        self,
        t_s: float,
        theta: float,
        mu_max: float,
        v_est: float,
        friction_force: float,
        slip: float,
        status: Status,
    ) -> can.Message:
        """``v_est`` in m/s, ``friction_force`` in N; values outside the DBC range saturate."""
        values = {
            "theta": theta,
            "mu_max": mu_max,
            "v_est": v_est,
            "friction_force": friction_force,
            "slip": slip,
            "status": float(status if type(status) is Status else Status(status)),
        }
        return self._frame("RoadEstimate", t_s, values, saturate=True)

    def road_condition(
        self,
        t_s: float,
        road_class: int,
        confidence: float,
        theta_age_s: float,
        tyre_force_n: float,
        slip_driven: float,
    ) -> can.Message:
        """The vehicle estimator's road class (``RoadClass`` value), confidence 0..1, age of
        the confident theta (s), tyre force (N) and driven slip; values saturate to the DBC."""
        values = {
            "road_class": float(road_class),
            "confidence": confidence,
            "theta_age": theta_age_s,
            "tyre_force": tyre_force_n,
            "slip_driven": slip_driven,
        }
        return self._frame("RoadCondition", t_s, values, saturate=True)

    def estimator_status(
        self,
        t_s: float,
        theta_std: float,
        innovation: float,
        rejected_format: int,
        rejected_e2e: int,
        rejected_value: int,
        overruns: int,
    ) -> can.Message:
        """Counts are totals since start; they go on the bus modulo 256 (see the DBC comment).

        ``InputGate.rejections_by_group()`` gives the three rejection totals.
        """
        values = {
            "theta_std": theta_std,
            "innovation": innovation,
            "rejected_format": rejected_format % STATUS_COUNT_MODULUS,
            "rejected_e2e": rejected_e2e % STATUS_COUNT_MODULUS,
            "rejected_value": rejected_value % STATUS_COUNT_MODULUS,
            "overruns": overruns % STATUS_COUNT_MODULUS,
        }
        return self._frame("EstimatorStatus", t_s, values, saturate=True)


def decode_frame(
    msg: can.Message, db: Database | None = None, data_ids: Mapping[str, int] | None = None
) -> tuple[str, dict[str, float]]:
    """``(message name, signal values)`` of a frame of ``dbc/roadest.dbc`` after its E2E check.

    ``status`` is returned as a :class:`Status`. Raises :class:`FrameError` for an unknown id, a
    wrong length or a CRC mismatch (the counter is not checked: that needs the history).
    """
    db = db or roadest_db()
    try:
        message = db.get_message_by_frame_id(msg.arbitration_id)
    except KeyError:
        raise FrameError("unknown_id", f"{msg.arbitration_id:#x}") from None
    data = bytes(msg.data)
    if len(data) != message.length:
        raise FrameError("wrong_dlc", f"{message.name}: {len(data)} bytes, want {message.length}")
    data_id = (data_ids or {}).get(message.name, default_data_id(message.frame_id))
    if data[0] != profile2_crc(data, data_id):
        raise FrameError("crc_mismatch", message.name)
    decoded = message.decode(data, decode_choices=False)
    assert isinstance(decoded, dict)  # not a container message
    values: dict[str, float] = {n: v for n, v in decoded.items() if isinstance(v, (int, float))}
    if "status" in values:
        values["status"] = Status(int(values["status"]))
    return message.name, values
