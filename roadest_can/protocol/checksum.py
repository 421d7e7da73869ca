"""Checksums of other vehicles' messages (the ``checksum`` entry of a signal map).

``sum``: length + the bytes of the frame id + the payload bytes with the checksum bits
cleared, modulo 2**bits (Toyota's 8-bit checksum in the last byte is this rule). ``xor``: the XOR
of the payload bytes with the checksum bits cleared, modulo 2**bits. ``autosar_profile2``: the
CRC8 of E2E Profile 2 (byte 0, data ID configurable).
"""

from __future__ import annotations

from collections.abc import Callable

from cantools.database.can.signal import Signal

from roadest_can.protocol.e2e import profile2_crc_fast

#: (frame id, payload) -> checksum the payload should carry
ChecksumFn = Callable[[int, bytes], int]

ALGORITHMS = ("sum", "xor", "autosar_profile2")


def signal_mask(signal: Signal, length: int) -> bytes:
    """A payload-sized mask with the bits of ``signal`` set (Intel or Motorola layout)."""
    mask = bytearray(length)
    pos = signal.start
    for _ in range(signal.length):
        mask[pos // 8] |= 1 << (pos % 8)
        if signal.byte_order == "little_endian":
            pos += 1
        elif pos % 8 == 0:  # Motorola: LSB-wards within the byte, then on to the next byte's MSB
            pos += 15
        else:
            pos -= 1
    return bytes(mask)


def make_checksum(
    algorithm: str, signal: Signal, length: int, data_id: int | None = None
) -> ChecksumFn:
    """The checksum function of one message; ``algorithm`` must be one of :data:`ALGORITHMS`."""
    keep = bytes(~m & 0xFF for m in signal_mask(signal, length))
    modulus = 1 << signal.length
    if algorithm == "sum":

        def checksum_sum(frame_id: int, data: bytes) -> int:
            total = len(data)
            while frame_id:
                total += frame_id & 0xFF
                frame_id >>= 8
            total += sum(b & k for b, k in zip(data, keep, strict=True))
            return total % modulus

        return checksum_sum
    if algorithm == "xor":

        def checksum_xor(frame_id: int, data: bytes) -> int:
            acc = 0
            for b, k in zip(data, keep, strict=True):
                acc ^= b & k
            return acc % modulus

        return checksum_xor
    if algorithm == "autosar_profile2":

        def checksum_p2(frame_id: int, data: bytes) -> int:
            return profile2_crc_fast(data, (frame_id & 0xFF) if data_id is None else data_id)

        return checksum_p2
    raise ValueError(f"unknown checksum algorithm {algorithm!r} (known: {', '.join(ALGORITHMS)})")
