"""python-can's socketcan interface on a real kernel vcan0: send/recv and kernel filters."""

from __future__ import annotations

import numpy as np
import pytest
from can import Message
from vcan_helpers import SENTINEL_ID, recv_all

pytestmark = pytest.mark.vcan


def random_frames(rng: np.random.Generator, n: int) -> list[Message]:
    frames = []
    for _ in range(n):
        extended = bool(rng.integers(2))
        arbitration_id = int(rng.integers(0x1FFFFFFF if extended else 0x7FE))
        data = bytes(rng.integers(256, size=int(rng.integers(9)), dtype=np.uint8))
        frames.append(Message(arbitration_id=arbitration_id, data=data, is_extended_id=extended))
    return frames


def same_frame(a: Message, b: Message) -> bool:
    return (a.arbitration_id, a.is_extended_id, bytes(a.data), a.is_fd) == (
        b.arbitration_id,
        b.is_extended_id,
        bytes(b.data),
        b.is_fd,
    )


def test_frames_pass_between_two_buses_in_order(open_bus):
    tx, rx = open_bus(), open_bus()
    sent = random_frames(np.random.default_rng(1), 40)
    for msg in [*sent, Message(arbitration_id=SENTINEL_ID, is_extended_id=False)]:
        tx.send(msg)
    got = recv_all(rx)
    assert [same_frame(a, b) for a, b in zip(sent, got, strict=True)] == [True] * len(sent)
    assert all(m.channel == "vcan0" for m in got)
    stamps = [m.timestamp for m in got]
    assert stamps == sorted(stamps)  # kernel receive timestamps: monotone, not a timing claim


def test_own_messages_come_back_only_when_asked(open_bus):
    echo, plain = open_bus(receive_own_messages=True), open_bus()
    msg = Message(arbitration_id=0x1ABCDE, data=b"\xde\xad", is_extended_id=True)
    echo.send(msg)
    back, seen = echo.recv(timeout=10), plain.recv(timeout=10)
    assert back is not None and same_frame(back, msg)  # its own frame, since it asked
    assert seen is not None and same_frame(seen, msg)  # any other socket sees it anyway
    reply = Message(arbitration_id=0x55, data=b"\x01", is_extended_id=False)
    plain.send(reply)
    got = echo.recv(timeout=10)
    assert got is not None and same_frame(got, reply)
    assert plain.recv(timeout=0.5) is None  # not its own frame: it did not ask


def test_kernel_filters_pass_only_matching_ids(open_bus):
    # standard ids 0x120-0x127 (mask 0x7F8) and one exact extended id; nothing else gets through
    filters = [
        {"can_id": 0x120, "can_mask": 0x7F8, "extended": False},
        {"can_id": 0x18FEF100, "can_mask": 0x1FFFFFFF, "extended": True},
    ]
    tx = open_bus()
    rx = open_bus(
        can_filters=[*filters, {"can_id": SENTINEL_ID, "can_mask": 0x7FF, "extended": False}]
    )
    wide = open_bus()
    rng = np.random.default_rng(2)
    sent = random_frames(rng, 60)
    sent += [Message(arbitration_id=i, is_extended_id=False) for i in range(0x118, 0x130)]
    sent += [Message(arbitration_id=0x18FEF100, is_extended_id=True, data=b"\x07")]
    sent += [Message(arbitration_id=0x120, is_extended_id=True)]  # extended 0x120: not standard
    for msg in [*sent, Message(arbitration_id=SENTINEL_ID, is_extended_id=False)]:
        tx.send(msg)

    def passes(m: Message) -> bool:
        if m.is_extended_id:
            return m.arbitration_id == 0x18FEF100
        return m.arbitration_id & 0x7F8 == 0x120

    expected = [m for m in sent if passes(m)]
    got = recv_all(rx)
    assert len(expected) >= 9
    assert [same_frame(a, b) for a, b in zip(expected, got, strict=True)] == [True] * len(got)
    assert len(recv_all(wide)) == len(sent)  # an unfiltered bus saw everything
