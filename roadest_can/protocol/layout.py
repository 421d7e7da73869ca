"""Signal layouts compiled from the cantools definitions, for the per-frame hot paths.

cantools defines every layout (start bit, length, byte order, sign, scale, offset); this module
only turns those definitions, once at load time, into a few integer operations per signal
(:class:`~roadest_can.kernels.unpack.FieldUnpacker` decodes,
:class:`~roadest_can.kernels.unpack.FieldPacker` encodes):
``int.from_bytes(payload, "little")``, a shift and a mask, the sign extension, and the scaling
done by the signal's own cantools conversion (``raw * scale + offset`` on decode,
``conversion.numeric_scaled_to_raw`` on encode), so the numbers are cantools' to the last bit.
A whole ``Message.decode`` or ``Message.encode`` checks and converts every signal of the message
through several layers of calls; the gate needs two or three signals of a 5-byte frame thousands of
times a second.

Only what is plainly expressible is compiled: integer signals with a linear or identity
conversion (a value table may be attached: decoding gives the number), in a non-multiplexed,
non-container message; for decoding, the signals asked for all little-endian (Intel) or all
big-endian (Motorola: the payload read as one big-endian integer, a Toyota's WHEEL_SPEEDS), for
encoding every signal little-endian. For anything else :func:`compile_values`,
:func:`compile_decoder` and :func:`compile_encoder` return ``None`` and the caller keeps cantools.
Each compiled function is checked against cantools on deterministic payloads (or values) as it is
built; a disagreement raises ``RuntimeError`` (a bug here, never a silent difference).
"""

from __future__ import annotations

import random
from collections.abc import Callable, Mapping, Sequence
from typing import Any

from cantools.database.can.message import Message
from cantools.database.can.signal import Signal
from cantools.database.conversion import (
    BaseConversion,
    IdentityConversion,
    LinearConversion,
    LinearIntegerConversion,
    NamedSignalConversion,
)

from roadest_can.kernels.unpack import (
    IDENTITY,
    LINEAR,
    LINEAR_INTEGER,
    FieldPacker,
    FieldSpec,
    FieldUnpacker,
    PackSpec,
)

Decoder = Callable[[bytes | bytearray], dict[str, float]]
Values = Callable[[bytes | bytearray], tuple[Any, ...]]
Encoder = Callable[[Mapping[str, float]], bytes]

#: payloads (decode) or value sets (encode) a compiled function is checked on at build time
SELF_CHECKS = 64


def _simple(signal: Signal, byte_order: str = "little_endian") -> bool:
    return (
        signal.byte_order == byte_order
        and not signal.is_float
        and not signal.is_multiplexer
        and not signal.multiplexer_ids
        and type(signal.conversion) in _CONVERSIONS
    )


_CONVERSIONS = (
    IdentityConversion,
    LinearConversion,
    LinearIntegerConversion,
    NamedSignalConversion,
)


def _compilable(message: Message) -> bool:
    return not message.is_container and not message.is_multiplexed()


def compile_values(message: Message, names: Sequence[str]) -> Values | None:
    """``payload -> (value, ...)``: the values of ``names`` of ``message`` in that order, as
    ``message.decode(payload, decode_choices=False)`` gives them; ``None`` when a signal's layout
    is not compiled (module doc).

    The function is a :class:`~roadest_can.kernels.unpack.FieldUnpacker` (compiled with the
    kernels): one ``int.from_bytes``, then per signal a shift, a mask, the sign extension and the
    scaling. The payload must already have the message's length (the gate checks it first).
    """
    big_endian = bool(names) and all(
        message.get_signal_by_name(name).byte_order == "big_endian" for name in names
    )
    specs = _field_specs(message, names, big_endian)
    if specs is None:
        return None
    values: Values = FieldUnpacker(specs, big_endian)
    return values if _check_values(message, values, tuple(names)) else None


def _field_specs(
    message: Message, names: Sequence[str], big_endian: bool = False
) -> list[FieldSpec] | None:
    """Per signal of ``names``: start bit, mask, sign bit (0: unsigned), scale, offset and
    whether the conversion is the identity; ``None`` when one is not compiled (module doc).

    ``big_endian``: every signal is Motorola and the start bit returned is the shift of its
    least significant bit in the payload read as a big-endian integer. cantools numbers a
    Motorola signal's start (its most significant bit) in the sawtooth order of the DBC;
    ``8 (start // 8) + 7 - start % 8`` is that bit counted from the first bit of the payload
    (``cantools.database.utils.start_bit``), and the signal's last bit ``length - 1`` after it."""
    if not _compilable(message):
        return None
    order = "big_endian" if big_endian else "little_endian"
    specs: list[FieldSpec] = []
    for name in names:
        signal = message.get_signal_by_name(name)
        if not _simple(signal, order):
            return None
        start = int(signal.start)
        if big_endian:
            msb = 8 * (start // 8) + 7 - start % 8
            start = 8 * message.length - msb - signal.length
            if start < 0:  # a signal running past the end of the payload: cantools' business
                return None
        # the numeric conversion (a value table only adds names, not used with decode_choices=False)
        conv = BaseConversion.factory(
            scale=signal.conversion.scale, offset=signal.conversion.offset, is_float=False
        )
        identity = type(conv) is IdentityConversion
        specs.append(
            (
                start,
                (1 << signal.length) - 1,
                1 << (signal.length - 1) if signal.is_signed else 0,
                None if identity else conv.scale,
                None if identity else conv.offset,
                identity,
            )
        )
    return specs


def compile_decoder(message: Message, names: Sequence[str]) -> Decoder | None:
    """``payload -> {name: value}`` for ``names`` of ``message``, as ``message.decode`` gives them
    (``decode_choices=False``); ``None`` when a signal's layout is not compiled (module doc).

    The payload must already have the message's length (the gate checks it first).
    """
    keys = tuple(dict.fromkeys(names))
    values = compile_values(message, keys)
    if values is None:
        return None

    def decode(payload: bytes | bytearray) -> dict[str, float]:
        return dict(zip(keys, values(payload), strict=True))

    return decode


def compile_encoder(message: Message) -> Encoder | None:
    """``{signal: scaled value} -> payload`` for every signal of ``message``, as
    ``message.encode(values, scaling=True, padding=False, strict=True)`` gives it for values that
    pass the strict check (the caller range-checks first); ``None`` when not compiled.

    A missing signal raises ``KeyError``.
    """
    if not _compilable(message) or not all(_simple(s) for s in message.signals):
        return None
    packer = FieldPacker([_pack_spec(s) for s in message.signals], message.length)
    return packer if _check_encoder(message, packer) else None


def _pack_spec(signal: Signal) -> PackSpec:
    """The signal's numeric conversion as :class:`FieldPacker` applies it (a value table only
    adds names: the number goes through the conversion it wraps, as in cantools)."""
    conv = BaseConversion.factory(
        scale=signal.conversion.scale, offset=signal.conversion.offset, is_float=False
    )
    kind = {IdentityConversion: IDENTITY, LinearIntegerConversion: LINEAR_INTEGER}.get(
        type(conv), LINEAR
    )
    mask = (1 << signal.length) - 1
    return (signal.name, int(signal.start), mask, kind, conv.scale, conv.offset)


def _check_values(message: Message, values: Values, names: tuple[str, ...]) -> bool:
    """True when ``values`` equals cantools on the checks; False when cantools itself cannot
    decode a payload of the message's length (a layout this module does not take over)."""
    rng = random.Random(message.frame_id)
    payloads = [bytes(message.length), b"\xff" * message.length]
    payloads += [rng.randbytes(message.length) for _ in range(SELF_CHECKS)]
    for payload in payloads:
        try:
            reference = message.decode(payload, decode_choices=False)
        except Exception:  # noqa: BLE001 - cantools raises several types; it stays in charge
            return False
        assert isinstance(reference, dict)
        for name, ours in zip(names, values(payload), strict=True):
            if ours != reference[name] or type(ours) is not type(reference[name]):
                raise RuntimeError(
                    f"compiled decoder of {message.name}.{name} disagrees with cantools on "
                    f"{payload.hex()}: {ours!r} != {reference[name]!r}"
                )
    return True


def _check_encoder(message: Message, encode: Encoder) -> bool:
    """True when ``encode`` equals cantools on the checks; False when cantools itself refuses a
    value inside a signal's declared range (a layout this module does not take over)."""
    rng = random.Random(message.frame_id)
    for k in range(SELF_CHECKS + 2):
        values: dict[str, float] = {}
        for s in message.signals:
            low = s.minimum if s.minimum is not None else 0.0
            high = s.maximum if s.maximum is not None else 0.0
            value = low if k == 0 else high if k == 1 else rng.uniform(low, high)
            values[s.name] = round(value) if isinstance(s.conversion.scale, int) else value
        try:
            reference = message.encode(values, scaling=True, padding=False, strict=True)
        except Exception:  # noqa: BLE001 - cantools raises several types; it stays in charge
            return False
        if encode(values) != reference:
            raise RuntimeError(
                f"compiled encoder of {message.name} disagrees with cantools on {values}: "
                f"{encode(values).hex()} != {reference.hex()}"
            )
    return True
