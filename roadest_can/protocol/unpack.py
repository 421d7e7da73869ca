"""The compiled form of :func:`roadest_can.protocol.layout.compile_values`.

Interpreted, generated straight-line code is the fastest way to pull a few signals out of a
payload, and ``layout`` generates it. Compiled with mypyc, that generated code would still run
interpreted; this class does the same integer operations in a compiled loop instead. ``layout``
picks it when this module is compiled, and checks it against cantools as it checks the generated
code: both give cantools' values to the last bit.
"""

from __future__ import annotations

from typing import Any, Literal

#: one signal: (start bit, mask, sign bit or 0 when unsigned, scale, offset, identity conversion)
FieldSpec = tuple[int, int, int, Any, Any, bool]


class FieldUnpacker:
    """``payload -> (value, ...)``: integer signals of one byte order, shifted, masked,
    sign-extended and scaled (``raw * scale + offset``, with cantools' own scale and offset
    objects). The start bits count from the least significant bit of the payload read as one
    integer in that byte order (``big_endian``: Motorola signals, whose start bits
    :mod:`~roadest_can.protocol.layout` converts)."""

    def __init__(self, fields: list[FieldSpec], big_endian: bool = False) -> None:
        self._fields = fields
        self._order: Literal["little", "big"] = "big" if big_endian else "little"

    def __call__(self, payload: bytes | bytearray) -> tuple[Any, ...]:
        bits = int.from_bytes(payload, self._order)
        values: list[Any] = []
        for start, mask, sign_bit, scale, offset, identity in self._fields:
            raw = (bits >> start) & mask
            if sign_bit and raw & sign_bit:
                raw -= mask + 1
            if identity:
                values.append(raw)
            else:
                values.append(raw * scale + offset)
        return tuple(values)
