"""``ip link set vcan0 down`` / ``up`` as python-can's socketcan bus sees it.

What python-can 4.x raises (documented here because the gateway relies on it): while the link is
down, ``send()`` raises ``can.CanOperationError`` with ``error_code == errno.ENETDOWN`` ("Failed to
transmit: Network is down"); a receiving socket gets the kernel's pending ENETDOWN once, as
``can.CanOperationError`` ("Error receiving: Network is down") from ``recv()``. After ``up`` the
same bus objects send and receive again: no reopen is needed.
"""

from __future__ import annotations

import errno

import can
import pytest
from vcan_helpers import TIMEOUT_S, ip_link

pytestmark = pytest.mark.vcan


def test_link_down_is_an_error_and_up_recovers_the_same_bus(open_bus, vcan0):
    tx, rx = open_bus(), open_bus()
    ip_link("set", vcan0, "down")

    with pytest.raises(can.CanOperationError) as sent:
        tx.send(can.Message(arbitration_id=0x100, data=b"\x01", is_extended_id=False))
    assert sent.value.error_code == errno.ENETDOWN

    with pytest.raises(can.CanOperationError) as received:
        rx.recv(timeout=TIMEOUT_S)
    assert received.value.error_code == errno.ENETDOWN
    assert rx.recv(timeout=0.2) is None  # the error is reported once, then the socket is quiet

    ip_link("set", vcan0, "up")
    tx.send(can.Message(arbitration_id=0x101, data=b"\x02", is_extended_id=False))
    msg = rx.recv(timeout=TIMEOUT_S)
    assert msg is not None and (msg.arbitration_id, bytes(msg.data)) == (0x101, b"\x02")
