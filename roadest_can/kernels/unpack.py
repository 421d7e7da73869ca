"""The frame unpacker: a message's signals out of its payload, for the per-frame gate.

:func:`roadest_can.protocol.layout.compile_values` turns cantools' definition of each signal
(start bit, length, sign, scale, offset) into a :data:`FieldSpec` once at load time and checks the
resulting :class:`FieldUnpacker` against cantools' own ``Message.decode`` as it is built: both give
cantools' values to the last bit. The layouts it takes are little-endian integer signals; anything
else stays with cantools (``layout`` returns ``None`` for it).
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
