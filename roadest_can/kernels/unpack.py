"""The frame unpacker: a message's signals out of its payload, for the per-frame gate.

:func:`roadest_can.protocol.layout.compile_values` turns cantools' definition of each signal
(start bit, length, sign, scale, offset) into a :data:`FieldSpec` once at load time and checks the
resulting :class:`FieldUnpacker` against cantools' own ``Message.decode`` as it is built: both give
cantools' values to the last bit. The layouts it takes are little-endian integer signals; anything
else stays with cantools (``layout`` returns ``None`` for it).
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any, Final, Literal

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


#: ``round(x)`` of a float (half to even, an int), the very function the builtin calls, without
#: the builtin's look-ups of ``round`` and ``__round__`` (the packer's per-signal cost)
_round_float: Final = float.__round__

#: one signal to encode: (name, start bit, mask, conversion kind, scale, offset); the kinds
#: are cantools' numeric conversions of an integer signal (:data:`IDENTITY`, ...)
PackSpec = tuple[str, int, int, int, Any, Any]
IDENTITY: Final = 0  #: ``round(value)``
LINEAR_INTEGER: Final = 1  #: integer scale and offset: exact when the division is
LINEAR: Final = 2  #: ``round((value - offset) / scale)``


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
        self._length = length
        # the specs as typed columns: native ints and floats in the loop, no tuple per signal
        self._names: list[str] = [f[0] for f in fields]
        self._starts: list[int] = [f[1] for f in fields]
        self._masks: list[int] = [f[2] for f in fields]
        self._kinds: list[int] = [f[3] for f in fields]
        self._scales: list[Any] = [f[4] for f in fields]
        self._offsets: list[Any] = [f[5] for f in fields]
        self._scales_f: list[float] = [float(f[4]) for f in fields]
        self._offsets_f: list[float] = [float(f[5]) for f in fields]

    def __reduce__(self) -> tuple[Any, tuple[Any, ...]]:
        return FieldPacker, (self._fields, self._length)  # compiled: copy and pickle

    def __call__(self, values: Mapping[str, Any]) -> bytes:
        bits = 0
        names, kinds = self._names, self._kinds
        for k in range(len(names)):
            value: Any = values[names[k]]
            kind = kinds[k]
            field: int
            if kind == LINEAR and type(value) is float:
                x: float = value
                field = _round_float((x - self._offsets_f[k]) / self._scales_f[k])
            elif kind == IDENTITY and type(value) is float:
                field = _round_float(value)
            elif kind == IDENTITY and type(value) is int:
                field = value  # round() of an int is the int
            elif kind == LINEAR_INTEGER:  # cantools: try to avoid a loss of precision
                offset, scale = self._offsets[k], self._scales[k]
                shifted: Any = value - offset
                quotient, remainder = divmod(shifted, scale)
                field = int(round(quotient if remainder == 0 else shifted / scale))
            elif kind == IDENTITY:
                field = int(round(value))
            else:
                field = int(round((value - self._offsets[k]) / self._scales[k]))
            bits |= (field & self._masks[k]) << self._starts[k]
        return bits.to_bytes(self._length, "little")
