"""The frame unpacker: a message's signals out of its payload, for the per-frame gate.

:func:`roadest_can.protocol.layout.compile_values` turns cantools' definition of each signal
(start bit, length, sign, scale, offset) into a :data:`FieldSpec` once at load time and checks the
resulting :class:`FieldUnpacker` against cantools' own ``Message.decode`` as it is built: both give
cantools' values to the last bit. The layouts it takes are little-endian integer signals; anything
else stays with cantools (``layout`` returns ``None`` for it).
"""

from __future__ import annotations

from collections.abc import Mapping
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
        self._big_endian = big_endian
        self._order: Literal["little", "big"] = "big" if big_endian else "little"

    def __reduce__(self) -> tuple[Any, tuple[Any, ...]]:
        return FieldUnpacker, (self._fields, self._big_endian)  # compiled: copy and pickle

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


#: one signal to encode: (name, start bit, mask, conversion kind, scale, offset); the kinds
#: are cantools' numeric conversions of an integer signal (:data:`IDENTITY`, ...)
PackSpec = tuple[str, int, int, int, Any, Any]
IDENTITY = 0  #: ``round(value)``
LINEAR_INTEGER = 1  #: integer scale and offset: exact when the division is
LINEAR = 2  #: ``round((value - offset) / scale)``


class FieldPacker:
    """``{signal: scaled value} -> payload``: the compiled form of
    :func:`roadest_can.protocol.layout.compile_encoder`, little-endian integer signals. Each
    value goes to its raw integer as cantools' ``numeric_scaled_to_raw`` of the signal's
    conversion does it, is masked and shifted into place. A linear conversion of a float value
    runs on C doubles: ``(value - offset) / scale`` with the scale and offset as floats is the
    same IEEE operation as on the Python objects (integers up to 2**53 convert exactly);
    anything else (an integer value, the integer conversion's exact division) runs on the
    Python objects as cantools does."""

    def __init__(self, fields: list[PackSpec], length: int) -> None:
        self._fields = fields
        self._linear = [(float(f[4]), float(f[5])) for f in fields]
        self._length = length

    def __reduce__(self) -> tuple[Any, tuple[Any, ...]]:
        return FieldPacker, (self._fields, self._length)  # compiled: copy and pickle

    def __call__(self, values: Mapping[str, Any]) -> bytes:
        bits = 0
        linear = self._linear
        for k, (name, start, mask, kind, scale, offset) in enumerate(self._fields):
            value: Any = values[name]
            if kind == LINEAR and type(value) is float:
                scale_f, offset_f = linear[k]
                x: float = value
                raw: Any = round((x - offset_f) / scale_f)
            elif kind == IDENTITY:
                raw = round(value)
            elif kind == LINEAR_INTEGER:  # cantools: try to avoid a loss of precision
                shifted: Any = value - offset
                quotient, remainder = divmod(shifted, scale)
                raw = round(quotient if remainder == 0 else shifted / scale)
            else:
                raw = round((value - offset) / scale)
            bits |= (int(raw) & mask) << start
        return bits.to_bytes(self._length, "little")
