"""Why a frame on an input id did not reach the estimator: :class:`RejectReason`, and the
``EstimatorStatus`` counter group each reason is reported in."""

from __future__ import annotations

import enum


class RejectReason(enum.Enum):
    """Why a frame on an input id did not reach the estimator."""

    ERROR_FRAME = "error_frame"
    REMOTE_FRAME = "remote_frame"
    FD_MISMATCH = "fd_mismatch"
    WRONG_DLC = "wrong_dlc"
    CRC_MISMATCH = "crc_mismatch"
    DECODE_ERROR = "decode_error"
    MISSING_SIGNAL = "missing_signal"
    COUNTER_REPEATED = "counter_repeated"
    COUNTER_JUMP = "counter_jump"
    COUNTER_SYNC = "counter_sync"
    NOT_FINITE = "not_finite"
    OUT_OF_RANGE = "out_of_range"
    TIMESTAMP = "timestamp"
    #: vehicle inputs (protocol.vehicle_gate, vehicle.estimator): a wheel's own fault bit set
    WHEEL_FAULT = "wheel_fault"
    #: a wheel speed whose innovation fails the chi-square gate of the vehicle estimator
    INNOVATION = "innovation"
    #: a value inside its range but physically implausible (acceleration against the wheels)
    IMPLAUSIBLE = "implausible"
    #: a signal that contradicts the others for too long (brake pressed while accelerating)
    STUCK = "stuck"

    @property
    def group(self) -> str:
        """The ``EstimatorStatus`` counter it is reported in: ``format``, ``e2e`` or ``value``."""
        return _GROUPS[self]


_GROUPS = {
    RejectReason.ERROR_FRAME: "format",
    RejectReason.REMOTE_FRAME: "format",
    RejectReason.FD_MISMATCH: "format",
    RejectReason.WRONG_DLC: "format",
    RejectReason.DECODE_ERROR: "format",
    RejectReason.MISSING_SIGNAL: "format",
    RejectReason.TIMESTAMP: "format",
    RejectReason.CRC_MISMATCH: "e2e",
    RejectReason.COUNTER_REPEATED: "e2e",
    RejectReason.COUNTER_JUMP: "e2e",
    RejectReason.COUNTER_SYNC: "e2e",
    RejectReason.NOT_FINITE: "value",
    RejectReason.OUT_OF_RANGE: "value",
    RejectReason.WHEEL_FAULT: "value",
    RejectReason.INNOVATION: "value",
    RejectReason.IMPLAUSIBLE: "value",
    RejectReason.STUCK: "value",
}
