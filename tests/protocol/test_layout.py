"""The compiled signal layouts (roadest_can.protocol.layout) give cantools' values to the last bit,
for little-endian and big-endian (Motorola) messages: the kernels' unpacker, the one decode path."""

from __future__ import annotations

import copy
import pickle
import random

import cantools
import pytest

from roadest_can.kernels.unpack import FieldPacker, FieldUnpacker
from roadest_can.protocol import layout
from roadest_can.resources import data_root

TOYOTA = data_root() / "dbc" / "vehicles" / "toyota_nodsu_pt_generated.dbc"
ROADEST = data_root() / "dbc" / "roadest.dbc"


@pytest.fixture(scope="module")
def toyota() -> cantools.database.can.Database:
    return cantools.database.load_file(str(TOYOTA), strict=False)


def _unpacker(message, names):
    """The unpacker for ``names`` (one byte order) built straight from the layout's specs."""
    big = message.get_signal_by_name(names[0]).byte_order == "big_endian"
    specs = layout._field_specs(message, names, big)
    assert specs is not None, (message.name, names)
    return FieldUnpacker(specs, big)


@pytest.mark.parametrize("name", ["WHEEL_SPEEDS", "KINEMATICS", "BRAKE_MODULE", "SPEED", "ENG2F41"])
def test_big_endian_inputs_of_the_rav4_map_decode_as_cantools(toyota, name) -> None:
    message = toyota.get_message_by_name(name)
    names = [s.name for s in message.signals]
    assert all(s.byte_order == "big_endian" for s in message.signals)
    assert layout.compile_values(message, names) is not None
    rng = random.Random(16)
    payloads = [rng.randbytes(message.length) for _ in range(500)]
    payloads += [bytes(message.length), b"\xff" * message.length]
    for values in (_unpacker(message, names), layout.compile_values(message, names)):
        for payload in payloads:
            reference = message.decode(payload, decode_choices=False)
            got = values(payload)
            for signal, ours in zip(names, got, strict=True):
                assert ours == reference[signal] and type(ours) is type(reference[signal]), (
                    name, signal, payload.hex())  # fmt: skip


def test_a_wheel_speed_is_where_the_dbc_puts_it(toyota) -> None:
    """WHEEL_SPEED_FR: 6|15@0+ (0.01,-67.67): the 15 bits after the fault bit of byte 0."""
    message = toyota.get_message_by_name("WHEEL_SPEEDS")
    values = layout.compile_values(message, ["WHEEL_SPEED_FR", "WHEEL_SPEED_FR_FAULT"])
    assert values is not None
    raw = 6767 + 5000  # 50.00 km/h
    payload = bytes([raw >> 8 | 0x80, raw & 0xFF]) + bytes(6)
    speed, fault = values(payload)
    assert speed == pytest.approx(50.0) and fault == 1


def test_mixed_byte_orders_stay_with_cantools(toyota) -> None:
    """A request mixing Intel and Motorola signals is not compiled (cantools decodes it)."""
    message = toyota.get_message_by_name("AIR_CONDITIONER")
    orders = {s.byte_order for s in message.signals}
    assert orders == {"big_endian", "little_endian"}
    assert layout.compile_values(message, [s.name for s in message.signals]) is None


def test_little_endian_roadest_messages_still_compile() -> None:
    db = cantools.database.load_file(str(ROADEST))
    for message in db.messages:
        names = [s.name for s in message.signals]
        assert layout.compile_values(message, names) is not None, message.name


def test_the_compiled_encoder_form_packs_as_cantools() -> None:
    """FieldPacker (the mypyc build's encoder) against cantools on random in-range values."""
    db = cantools.database.load_file(str(ROADEST))
    rng = random.Random(7)
    for message in db.messages:
        packer = FieldPacker([layout._pack_spec(s) for s in message.signals], message.length)
        for k in range(300):
            values: dict[str, float] = {}
            for s in message.signals:
                value = (
                    s.minimum
                    if k == 0
                    else s.maximum
                    if k == 1
                    else rng.uniform(s.minimum, s.maximum)
                )
                values[s.name] = round(value) if isinstance(s.conversion.scale, int) else value
            reference = message.encode(values, scaling=True, padding=False, strict=True)
            assert packer(values) == reference, (message.name, values)


def test_compiled_layouts_copy_and_pickle() -> None:
    """The encoder is deep-copied by tests and pickled with a gateway's objects."""
    db = cantools.database.load_file(str(ROADEST))
    message = db.get_message_by_name("RoadEstimate")
    packer = FieldPacker([layout._pack_spec(s) for s in message.signals], message.length)
    names = [s.name for s in message.signals]
    unpacker = FieldUnpacker(layout._field_specs(message, names), False)
    payload = bytes(range(8))
    values = dict(zip(names, unpacker(payload), strict=True))
    for copy_of in (copy.deepcopy, lambda x: pickle.loads(pickle.dumps(x))):
        assert copy_of(unpacker)(payload) == unpacker(payload)
        assert copy_of(packer)(values) == packer(values)
