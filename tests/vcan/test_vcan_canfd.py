"""CAN FD on vcan: 64-byte frames with bit-rate switch, between python-can and can-utils."""

from __future__ import annotations

from pathlib import Path

import can
import pytest
from vcan_helpers import SENTINEL_ID, TIMEOUT_S, recv_all, run_tool

pytestmark = pytest.mark.vcan
CANFD_MTU = 72


@pytest.fixture(autouse=True)
def fd_capable(vcan0):
    mtu = int((Path("/sys/class/net") / vcan0 / "mtu").read_text())
    if mtu < CANFD_MTU:
        pytest.fail(f"{vcan0} has MTU {mtu}: run `ip link set {vcan0} mtu 72` for CAN FD")


def test_fd_frame_of_64_bytes_with_brs_round_trips(open_bus):
    tx, rx = open_bus(fd=True), open_bus(fd=True)
    payload = bytes(range(64))
    tx.send(can.Message(arbitration_id=0x42, data=payload, is_fd=True, bitrate_switch=True))
    tx.send(can.Message(arbitration_id=0x43, data=b"\x01\x02", is_fd=False))
    tx.send(can.Message(arbitration_id=SENTINEL_ID, is_extended_id=False))
    fd_msg, classic = recv_all(rx)
    assert fd_msg.is_fd and fd_msg.bitrate_switch and bytes(fd_msg.data) == payload
    assert not classic.is_fd and bytes(classic.data) == b"\x01\x02"


def test_classic_socket_does_not_receive_fd_frames(open_bus):
    tx, classic_rx = open_bus(fd=True), open_bus(fd=False)
    tx.send(can.Message(arbitration_id=0x44, data=bytes(12), is_fd=True))
    tx.send(can.Message(arbitration_id=0x45, data=b"\x09", is_fd=False))
    tx.send(can.Message(arbitration_id=SENTINEL_ID, is_extended_id=False))
    got = recv_all(classic_rx)
    assert [(m.arbitration_id, m.is_fd) for m in got] == [(0x45, False)]


def test_cansend_fd_frame_reaches_python_can(open_bus):
    rx = open_bus(fd=True)
    payload = bytes(range(0xA0, 0xA0 + 48))
    run_tool("cansend", "vcan0", f"1F334455##1{payload.hex()}")  # flags 1: bit-rate switch
    msg = rx.recv(timeout=TIMEOUT_S)
    assert msg is not None
    assert (msg.arbitration_id, msg.is_extended_id, msg.is_fd, msg.bitrate_switch) == (
        0x1F334455,
        True,
        True,
        True,
    )
    assert bytes(msg.data) == payload


def test_candump_records_fd_frames_in_its_log_format(open_bus, candump):
    tx = open_bus(fd=True)
    payload = bytes(range(16))
    tx.send(can.Message(arbitration_id=0x321, data=payload, is_fd=True, is_extended_id=False))
    tx.send(can.Message(arbitration_id=0x322, data=payload, is_fd=True, bitrate_switch=True))
    (plain, brs) = [line.split(" ", 2)[1:] for line in candump.stop()]
    # candump -L: <id>##<flags nibble><data>; the nibble has BRS = 1 (and FDF = 4 in newer
    # can-utils, which mark every FD frame with it)
    for (iface, frame), ident, brs_flag in ((plain, "321", 0), (brs, "00000322", 1)):
        frame_id, _, rest = frame.partition("##")
        assert (iface, frame_id, rest[1:]) == ("vcan0", ident, payload.hex().upper())
        assert int(rest[0], 16) & 0x3 == brs_flag
