"""Frame: the one frame type of the core (compiled or interpreted, it behaves the same)."""

from __future__ import annotations

import can
import pytest

from roadest_can.frame import FIELDS, Frame


def test_equal_by_value_unhashable_and_readable() -> None:
    a = Frame(1.5, 0x100, b"\x01\x02", channel="vcan0")
    assert a == Frame(1.5, 0x100, b"\x01\x02", channel="vcan0")
    assert a != Frame(1.5, 0x100, b"\x01\x03", channel="vcan0")
    assert a != (1.5, 0x100, b"\x01\x02")
    assert a.dlc == 2
    with pytest.raises(TypeError):
        hash(a)
    text = repr(a)
    assert text.startswith("Frame(timestamp=1.5, arbitration_id=256, data=b'\\x01\\x02'")
    assert all(f"{name}=" in text for name in FIELDS)


def test_from_message_keeps_every_field_and_the_received_dlc() -> None:
    msg = can.Message(
        timestamp=2.25, arbitration_id=0x1ABCDE, is_extended_id=True, is_fd=True,
        bitrate_switch=True, data=bytes(range(12)), channel="can1", dlc=12,
    )  # fmt: skip
    frame = Frame.from_message(msg)
    assert frame == Frame(2.25, 0x1ABCDE, bytes(range(12)), True, True, False, False, "can1",
                          True, False, 12)  # fmt: skip
    short = can.Message(arbitration_id=0x100, data=b"\x00" * 5, dlc=8, check=False)
    assert Frame.from_message(short).dlc == 8  # what was received, not len(data)
