"""The kinds of input the gates pass on (one enum for the signal maps, the gates and the cores).

A kind is named once, when a signal map is loaded: its keys (``omega``, ``wheel_speeds.fl``,
``accel_x``, ...) become :class:`InputKind` members there, and every later stage (the gates'
samples, the cores, the vehicle estimator's wheels) compares members. Not compiled: the compiled
modules use its members as objects.
"""

from __future__ import annotations

import enum


class InputKind(str, enum.Enum):
    """One input of the estimators; the value is the signal map's key (a wheel's is
    ``wheel_<fl|fr|rl|rr>``, its key ``wheel_speeds.<fl|fr|rl|rr>``).

    A ``str`` enum: a member hashes and compares as its value, so a dict keyed by kind (a
    :class:`~roadest_can.protocol.vehicle_gate.VehicleSample`'s values) is read with either, and
    a member formats as its value in log lines and files (as 3.11's ``enum.StrEnum``; the package
    supports 3.10).
    """

    OMEGA = "omega"  #: rad/s, the wheel speed of the one-wheel estimators
    TORQUE = "torque"  #: N m, the wheel torque of the one-wheel estimators
    WHEEL_FL = "wheel_fl"  #: m/s at the circumference, front left wheel (vehicle maps)
    WHEEL_FR = "wheel_fr"  #: m/s, front right
    WHEEL_RL = "wheel_rl"  #: m/s, rear left
    WHEEL_RR = "wheel_rr"  #: m/s, rear right
    ACCEL_X = "accel_x"  #: m/s^2, longitudinal acceleration
    DRIVE_FORCE = "drive_force"  #: N, drive force at the wheels
    DRIVE_TORQUE = "drive_torque"  #: N m at the wheels (signal x gear ratio x efficiency)
    BRAKE_PRESSED = "brake_pressed"  #: 0/1
    BRAKE_PRESSURE = "brake_pressure"  #: the map's unit x gain
    VEHICLE_SPEED = "vehicle_speed"  #: m/s

    def __str__(self) -> str:
        return str.__str__(self)

    def __format__(self, format_spec: str) -> str:
        return str.__format__(self, format_spec)

    @property
    def is_wheel(self) -> bool:
        """One of the four wheel speeds of a vehicle map."""
        return self in WHEEL_KINDS

    @property
    def map_key(self) -> str:
        """The dotted key of this input in a signal map (``wheel_speeds.fl``, ``accel_x``)."""
        return f"wheel_speeds.{self.value[len('wheel_') :]}" if self.is_wheel else self.value


#: the inputs of a one-wheel signal map and of ``dbc/roadest.dbc``
ONE_WHEEL_KINDS = (InputKind.OMEGA, InputKind.TORQUE)
#: the wheel speeds of a vehicle map, in the order fl, fr, rl, rr
WHEEL_KINDS = (InputKind.WHEEL_FL, InputKind.WHEEL_FR, InputKind.WHEEL_RL, InputKind.WHEEL_RR)
