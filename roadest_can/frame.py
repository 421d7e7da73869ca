"""One received CAN frame, as the gateway core handles it, whatever it came from.

:class:`Frame` has :class:`can.Message`'s attribute names. The log reader builds them directly;
a live ``can.Message`` is copied into one at the gate (:meth:`Frame.from_message`), so the hot
path reads one native type (compiled, its attributes are C fields).
"""

from __future__ import annotations

import can

#: the attributes of a :class:`Frame`, in constructor order
FIELDS = (
    "timestamp",
    "arbitration_id",
    "data",
    "is_extended_id",
    "is_fd",
    "is_remote_frame",
    "is_error_frame",
    "channel",
    "bitrate_switch",
    "error_state_indicator",
    "dlc",
)


class Frame:
    """A CAN frame with :class:`can.Message`'s attribute names (a cheap stand-in for it).

    A plain class rather than a named tuple: compiled (mypyc), building one is a C struct
    allocation and reading a field is a C field access, which matters at two frames per
    millisecond of log.
    """

    __slots__ = FIELDS

    def __init__(
        self,
        timestamp: float,
        arbitration_id: int,
        data: bytes,
        is_extended_id: bool = False,
        is_fd: bool = False,
        is_remote_frame: bool = False,
        is_error_frame: bool = False,
        channel: str | None = None,
        bitrate_switch: bool = False,
        error_state_indicator: bool = False,
        dlc: int = -1,
    ) -> None:
        """``dlc`` is the frame's data length code as received; by default ``len(data)``."""
        self.timestamp = timestamp
        self.arbitration_id = arbitration_id
        self.data = data
        self.is_extended_id = is_extended_id
        self.is_fd = is_fd
        self.is_remote_frame = is_remote_frame
        self.is_error_frame = is_error_frame
        self.channel = channel
        self.bitrate_switch = bitrate_switch
        self.error_state_indicator = error_state_indicator
        self.dlc = len(data) if dlc < 0 else dlc

    def _fields(self) -> tuple[object, ...]:
        return (
            self.timestamp,
            self.arbitration_id,
            self.data,
            self.is_extended_id,
            self.is_fd,
            self.is_remote_frame,
            self.is_error_frame,
            self.channel,
            self.bitrate_switch,
            self.error_state_indicator,
            self.dlc,
        )

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, Frame):
            return NotImplemented
        return self._fields() == other._fields()

    __hash__ = None  # type: ignore[assignment]  # mutable, compared by value

    def __repr__(self) -> str:
        pairs = zip(FIELDS, self._fields(), strict=True)
        return f"Frame({', '.join(f'{name}={value!r}' for name, value in pairs)})"

    @classmethod
    def from_message(cls, msg: can.Message) -> Frame:
        return cls(
            msg.timestamp,
            msg.arbitration_id,
            bytes(msg.data),
            msg.is_extended_id,
            msg.is_fd,
            msg.is_remote_frame,
            msg.is_error_frame,
            None if msg.channel is None else str(msg.channel),
            msg.bitrate_switch,
            msg.error_state_indicator,
            msg.dlc,
        )
