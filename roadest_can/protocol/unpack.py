"""The compiled form of :func:`roadest_can.protocol.layout.compile_values`.

Interpreted, generated straight-line code is the fastest way to pull a few signals out of a
payload, and ``layout`` generates it. Compiled with mypyc, that generated code would still run
interpreted; this class does the same integer operations in a compiled loop instead. ``layout``
picks it when this module is compiled, and checks it against cantools as it checks the generated
code: both give cantools' values to the last bit.
"""

from __future__ import annotations

from typing import Any

#: one signal: (start bit, mask, sign bit or 0 when unsigned, scale, offset, identity conversion)
FieldSpec = tuple[int, int, int, Any, Any, bool]


class FieldUnpacker:
    """``payload -> (value, ...)``: little-endian integer signals, shifted, masked, sign-extended
    and scaled (``raw * scale + offset``, with cantools' own scale and offset objects)."""

    def __init__(self, fields: list[FieldSpec]) -> None:
        self._fields = fields

    def __call__(self, payload: bytes | bytearray) -> tuple[Any, ...]:
        bits = int.from_bytes(payload, "little")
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
