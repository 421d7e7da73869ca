"""AUTOSAR E2E Profile 2 as ``cantools`` computes it: CRC8 in byte 0, counter in byte 1 low nibble.

The CRC is ``cantools.autosar.end_to_end.compute_profile2_crc(payload, data_id)``: CRC-8/AUTOSAR
(polynomial 0x2F, initial value and final XOR 0xFF) over ``payload[1:]`` followed by the data ID.
:func:`profile2_crc` calls that function directly. The receive path checks several thousand frames
a second, and cantools' bitwise CRC costs about four times a whole cantools decode;
:func:`profile2_crc_fast` gets the same number from a 256-entry table built at import from the CRC
parameters that cantools uses (``crccheck.crc.Crc8Autosar``) and checked there against cantools on
known payloads. :func:`protect` (the senders) uses the table too; :func:`profile2_crc_for` is the
receiver's per-input form, the data ID and final XOR folded into a second table.
"""

from __future__ import annotations

from collections.abc import Callable

from cantools.autosar.end_to_end import compute_profile2_crc
from crccheck.crc import Crc8Autosar  # the class cantools' compute_profile2_crc uses

COUNTER_MODULUS = 16  #: Profile 2 counter: 4 bits, low nibble of byte 1


def _table(poly: int) -> tuple[int, ...]:
    table = []
    for value in range(256):
        crc = value
        for _ in range(8):
            crc = ((crc << 1) ^ poly) & 0xFF if crc & 0x80 else (crc << 1) & 0xFF
        table.append(crc)
    return tuple(table)


_TABLE = _table(Crc8Autosar._poly)
_INIT: int = int(Crc8Autosar._initvalue)
_XOR_OUT: int = int(Crc8Autosar._xor_output)


def profile2_crc(payload: bytes | bytearray, data_id: int) -> int:
    """The Profile 2 CRC of ``payload`` (byte 0 is not covered) as cantools computes it."""
    crc = compute_profile2_crc(bytes(payload), data_id)
    if crc is None:
        raise ValueError(f"E2E Profile 2 needs at least 2 bytes, got {len(payload)}")
    return crc


def profile2_crc_fast(payload: bytes | bytearray, data_id: int) -> int:
    """Same value as :func:`profile2_crc`, table driven (the receive hot path)."""
    table = _TABLE
    crc = _INIT
    for byte in payload[1:]:
        crc = table[crc ^ byte]
    return table[crc ^ data_id] ^ _XOR_OUT


def profile2_crc_for(data_id: int) -> Callable[[bytes], int]:
    """``payload -> profile2_crc_fast(payload, data_id)`` for one data ID (checked against cantools
    as it is built): the last table step and the final XOR are one lookup in a table for that ID.
    The payload is ``bytes`` (a received frame's data): indexed, compiled, each step is a C
    lookup."""
    table: tuple[int, ...] = _TABLE
    final: tuple[int, ...] = tuple(table[crc ^ data_id] ^ _XOR_OUT for crc in range(256))
    init: int = _INIT

    def crc(payload: bytes) -> int:
        value = init
        for k in range(1, len(payload)):
            value = table[value ^ payload[k]]
        return final[value]

    for payload in (b"\x00\x00", bytes(range(8)), b"\xff" * 5):
        if crc(payload) != profile2_crc(payload, data_id):
            raise RuntimeError(f"CRC table for data ID {data_id:#x} disagrees with cantools")
    return crc


def protect(payload: bytes | bytearray, counter: int, data_id: int) -> bytearray:
    """``payload`` with ``counter`` in the low nibble of byte 1 and the CRC in byte 0."""
    out = bytearray(payload)
    if len(out) < 2:
        raise ValueError(f"E2E Profile 2 needs at least 2 bytes, got {len(out)}")
    out[1] = (out[1] & 0xF0) | (counter % COUNTER_MODULUS)
    out[0] = profile2_crc_fast(out, data_id)
    return out


def default_data_id(frame_id: int) -> int:
    """The data ID of a frame unless configured otherwise: the low byte of its id."""
    return frame_id & 0xFF


def _self_check() -> None:
    for payload, data_id in ((b"\x00\x00", 0), (bytes(range(8)), 0x01), (b"\xff" * 5, 0xF0)):
        if profile2_crc_fast(payload, data_id) != profile2_crc(payload, data_id):
            raise RuntimeError("CRC table disagrees with cantools' compute_profile2_crc")


_self_check()
