"""Interop with the real can-utils: cansend, candump -L and canplayer against python-can."""

from __future__ import annotations

import can
import numpy as np
import pytest
from vcan_helpers import SENTINEL_ID, TIMEOUT_S, recv_all, run_tool

pytestmark = pytest.mark.vcan


def test_cansend_frames_reach_python_can(open_bus):
    rx = open_bus()
    run_tool("cansend", "vcan0", "123#DEADBEEF")
    run_tool("cansend", "vcan0", "1ABCDEF0#11223344")
    run_tool("cansend", "vcan0", "0F0#")
    run_tool("cansend", "vcan0", f"{SENTINEL_ID:03X}#")
    got = [(m.arbitration_id, m.is_extended_id, bytes(m.data)) for m in recv_all(rx)]
    assert got == [
        (0x123, False, bytes.fromhex("DEADBEEF")),
        (0x1ABCDEF0, True, bytes.fromhex("11223344")),
        (0x0F0, False, b""),
    ]


def test_candump_log_of_python_can_traffic_reads_back(open_bus, candump, tmp_path):
    tx = open_bus()
    rng = np.random.default_rng(3)
    sent = [
        can.Message(
            arbitration_id=int(rng.integers(0x700)),
            data=bytes(rng.integers(256, size=int(rng.integers(9)), dtype=np.uint8)),
            is_extended_id=False,
        )
        for _ in range(25)
    ]
    for msg in sent:
        tx.send(msg)
    lines = candump.stop()
    assert all(" vcan0 " in line for line in lines), lines
    log = tmp_path / "recorded.log"
    log.write_text("\n".join(lines) + "\n")
    with can.LogReader(log) as reader:  # .log: python-can's reader of the candump -L format
        read = list(reader)
    assert [(m.arbitration_id, bytes(m.data)) for m in read] == [
        (m.arbitration_id, bytes(m.data)) for m in sent
    ]


def write_candump_log(path, rng: np.random.Generator, n: int) -> list[tuple[int, bool, bytes]]:
    """A candump -L log of ``n`` random frames 2 ms apart on vcan0; returns what is in it."""
    frames, lines = [], []
    for i in range(n):
        extended = bool(rng.integers(2))
        arbitration_id = int(rng.integers(0x1FFFFFFF if extended else 0x7FE))
        data = bytes(rng.integers(256, size=int(rng.integers(9)), dtype=np.uint8))
        ident = f"{arbitration_id:08X}" if extended else f"{arbitration_id:03X}"
        lines.append(f"({1700000000 + i * 0.002:.6f}) vcan0 {ident}#{data.hex().upper()}")
        frames.append((arbitration_id, extended, data))
    lines.append(f"({1700000000 + n * 0.002:.6f}) vcan0 {SENTINEL_ID:03X}#")
    path.write_text("\n".join(lines) + "\n")
    return frames


def test_canplayer_replays_a_candump_log_onto_vcan0(open_bus, tmp_path):
    log = tmp_path / "traffic.log"
    expected = write_candump_log(log, np.random.default_rng(4), 50)
    rx = open_bus()
    run_tool("canplayer", "-I", str(log))
    got = [(m.arbitration_id, m.is_extended_id, bytes(m.data)) for m in recv_all(rx)]
    assert got == expected


def test_canplayer_maps_the_logged_interface_onto_vcan0(open_bus, tmp_path):
    log = tmp_path / "can0.log"
    log.write_text(
        f"(1700000000.000000) can0 321#0102\n(1700000000.001000) can0 {SENTINEL_ID:03X}#\n"
    )
    rx = open_bus()
    run_tool("canplayer", "-I", str(log), "vcan0=can0")
    msg = rx.recv(timeout=TIMEOUT_S)
    assert msg is not None and (msg.arbitration_id, bytes(msg.data)) == (0x321, b"\x01\x02")
