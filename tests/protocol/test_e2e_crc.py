"""The E2E Profile 2 CRC is the one cantools computes; the fast receive path agrees with it."""

from __future__ import annotations

import numpy as np
from cantools.autosar.end_to_end import compute_profile2_crc

from roadest_can.protocol.e2e import default_data_id, profile2_crc, profile2_crc_fast, protect


def test_fast_crc_equals_cantools_on_random_payloads() -> None:
    rng = np.random.default_rng(20030101)
    for _ in range(3000):
        length = int(rng.integers(2, 9))
        payload = bytes(rng.integers(0, 256, size=length, dtype=np.uint8))
        data_id = int(rng.integers(0, 256))
        assert profile2_crc_fast(payload, data_id) == compute_profile2_crc(payload, data_id)


def test_fast_crc_equals_cantools_for_every_data_id() -> None:
    payload = bytes([0x00, 0x13, 0x37, 0xC0, 0xFF])
    for data_id in range(256):
        assert profile2_crc_fast(payload, data_id) == compute_profile2_crc(payload, data_id)


def test_protect_places_counter_and_crc() -> None:
    payload = bytearray([0, 0xA0, 1, 2, 3])
    out = protect(payload, 0x17, data_id=0x01)
    assert out[1] == 0xA7  # high nibble kept, counter modulo 16 in the low nibble
    assert out[0] == profile2_crc(out, 0x01) == compute_profile2_crc(bytes(out), 0x01)
    assert out[2:] == payload[2:]


def test_byte0_is_not_covered_and_data_id_is() -> None:
    a = protect(bytearray(5), 3, 0x00)
    b = bytearray(a)
    b[0] ^= 0xFF
    assert profile2_crc(b, 0x00) == a[0]
    assert profile2_crc(a, 0x01) != a[0]


def test_default_data_id_is_low_byte_of_frame_id() -> None:
    assert [default_data_id(i) for i in (0x100, 0x101, 0x300, 0x301, 0x7F0)] == [0, 1, 0, 1, 0xF0]
