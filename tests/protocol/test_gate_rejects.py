"""Every class of bad frame is rejected, counted by reason, and changes no state."""

from __future__ import annotations

import copy
import logging
import math
import re
import struct

import can
import pytest

from roadest_can.protocol import (
    InputGate,
    InputSample,
    RejectReason,
    Status,
    load_signal_map,
    signal_map_gate,
)
from roadest_can.protocol.e2e import protect

R = RejectReason


def snapshot(gate: InputGate) -> list:
    """The state a frame may change: freshness and counter baselines of each input."""
    return [
        (inp.freshness.last_t_s, list(inp.freshness._intervals), inp.counter.last)
        for inp in gate._inputs.values()
    ]


def primed(gate: InputGate, encoder) -> float:
    for i in range(5):
        assert gate.process(encoder.wheel_speed(0.001 * i, 10.0)) is not None
        assert gate.process(encoder.wheel_torque(0.001 * i, 1.0)) is not None
    return 0.004


def frame(data: bytes | bytearray, frame_id: int = 0x100, t_s: float = 0.005, **kw) -> can.Message:
    return can.Message(
        timestamp=t_s, arbitration_id=frame_id, is_extended_id=False, data=data, **kw
    )


def raw_wheel_speed(raw_omega: int, counter: int, length: int = 5) -> bytearray:
    payload = bytearray(length)
    payload[2:5] = (raw_omega & 0xFFFFFF).to_bytes(3, "little")
    return protect(payload, counter, 0x00)


def test_accepts_and_converts(gate, encoder) -> None:
    sample = gate.process(encoder.wheel_speed(0.25, 12.3456))
    assert isinstance(sample, InputSample)
    assert (sample.kind, sample.t_s) == ("omega", 0.25)
    assert sample.value == pytest.approx(12.3456, abs=1e-4)
    sample = gate.process(encoder.wheel_torque(0.25, -0.75))
    assert sample is not None and sample.kind == "torque" and sample.value == pytest.approx(-0.75)
    assert gate.accepted == 2 and gate.rejected == 0


def bad_frames(encoder) -> list[tuple[RejectReason, can.Message]]:
    """One bad frame per reason, each following the primed sequence (next counter 5)."""
    good = encoder.wheel_speed(0.005, 10.0)  # counter 5
    flipped = bytearray(good.data)
    flipped[3] ^= 0x10
    out_of_range = raw_wheel_speed(int(450 / 1e-4), 5)
    too_low = raw_wheel_speed(int(-150 / 1e-4), 5)
    return [
        (R.ERROR_FRAME, frame(b"", frame_id=0x20000004 & 0x7FF, is_error_frame=True)),
        (R.REMOTE_FRAME, frame(b"", is_remote_frame=True, dlc=5)),
        (R.FD_MISMATCH, frame(good.data, is_fd=True)),
        (R.WRONG_DLC, frame(bytes(good.data) + b"\x00")),
        (R.WRONG_DLC, frame(bytes(good.data)[:4])),
        (R.CRC_MISMATCH, frame(flipped)),
        (R.CRC_MISMATCH, frame(protect(good.data, 5, 0x01))),  # wrong data ID
        (R.COUNTER_REPEATED, frame(raw_wheel_speed(100000, 4))),
        (R.COUNTER_JUMP, frame(raw_wheel_speed(100000, 12))),
        (R.OUT_OF_RANGE, frame(out_of_range)),
        (R.OUT_OF_RANGE, frame(too_low)),
        (R.TIMESTAMP, frame(good.data, t_s=0.001)),
        (R.TIMESTAMP, frame(good.data, t_s=math.nan)),
    ]


@pytest.mark.parametrize("index", range(13))
def test_each_bad_frame_class_is_rejected_counted_and_changes_nothing(gate, encoder, index) -> None:
    primed(gate, encoder)
    reason, msg = bad_frames(copy.deepcopy(encoder))[index]
    before = snapshot(gate)
    accepted = gate.accepted
    assert gate.process(msg) is None
    assert gate.rejections[reason] == 1 and gate.rejected == 1
    assert gate.accepted == accepted
    if reason is not R.COUNTER_JUMP:  # a jump moves the counter baseline (resync), nothing else
        assert snapshot(gate) == before
    else:
        assert [s[:2] for s in snapshot(gate)] == [s[:2] for s in before]


def test_after_rejections_the_sequence_continues(gate, encoder) -> None:
    primed(gate, encoder)
    for _, msg in bad_frames(copy.deepcopy(encoder)):
        if msg.arbitration_id == 0x100 and not msg.is_error_frame:
            gate.process(msg)
    # the jump to 12 started a resync; the ECU's own next frames (5, 6, ...) resynchronise
    results = [gate.process(encoder.wheel_speed(0.005 + 0.001 * i, 10.0)) for i in range(4)]
    assert results[0] is None and results[1] is None  # counter 5 after 12: jump; 6: sync
    assert results[2] is not None and results[3] is not None


def test_not_finite_from_float_signal(tmp_path) -> None:
    dbc = tmp_path / "float.dbc"
    dbc.write_text(
        'VERSION ""\nBS_:\nBU_: A\nBO_ 16 SPEEDS: 4 A\n'
        ' SG_ W : 0|32@1- (1,0) [-100|100] "rad/s" A\n'
        "SIG_VALTYPE_ 16 W : 1;\n"
    )
    sm = tmp_path / "map.yaml"
    sm.write_text(
        f"dbc: {dbc}\nwheel_radius_m: 0.3\nomega: {{message: SPEEDS, signal: W, unit: rad/s}}\n"
    )
    gate = signal_map_gate(load_signal_map(sm))
    assert gate.process(frame(struct.pack("<f", 3.5), frame_id=16)).value == 3.5
    for bad in (math.nan, math.inf):
        assert gate.process(frame(struct.pack("<f", bad), frame_id=16, t_s=1.0)) is None
    assert gate.rejections[R.NOT_FINITE] == 2 and gate.accepted == 1


def test_unknown_ids_are_ignored_not_rejected(gate, encoder) -> None:
    msgs = [
        frame(b"\x00" * 8, frame_id=0x102),
        frame(b"\x00" * 5, frame_id=0x300),
        can.Message(arbitration_id=0x100, is_extended_id=True, data=encoder.wheel_speed(0, 1).data),
        frame(b"", frame_id=0x123, is_remote_frame=True),
    ]
    for msg in msgs:
        assert gate.process(msg) is None
    assert gate.ignored == 4 and gate.rejected == 0 and gate.accepted == 0


def test_can_filters_pass_exactly_the_inputs(gate) -> None:
    filters = gate.can_filters()
    assert sorted(f["can_id"] for f in filters) == [0x100, 0x101]
    assert all(f["can_mask"] == 0x7FF and f["extended"] is False for f in filters)
    with can.Bus(
        interface="virtual",
        channel="protocol_filters",
        receive_own_messages=True,
        can_filters=filters,
    ) as bus:
        bus.send(can.Message(arbitration_id=0x100, data=b"\x00" * 5, is_extended_id=False))
        bus.send(can.Message(arbitration_id=0x0AA, data=b"\x00" * 8, is_extended_id=False))
        received = [bus.recv(0.2), bus.recv(0.05)]
    assert received[0] is not None and received[0].arbitration_id == 0x100
    assert received[1] is None


def test_timeout_resets_counter_so_a_restarted_ecu_is_accepted(gate, encoder) -> None:
    primed(gate, encoder)
    restarted = frame(raw_wheel_speed(100000, 11), t_s=1.0)  # 1 s later, any counter
    assert gate.process(restarted) is not None


def test_validity_feeds_status(gate, encoder) -> None:
    assert gate.validity(0.0).status is Status.SENSOR_TIMEOUT  # never seen
    t = primed(gate, encoder)
    assert gate.validity(t).status is Status.OK
    for i in range(5, 50):
        gate.process(encoder.wheel_speed(0.001 * i, 10.0))
    assert gate.validity(0.049).torque.state.value == "stale"
    assert gate.validity(0.049).status is Status.SENSOR_TIMEOUT


def suppressed_tail(gate: InputGate) -> int:
    """Rejections suppressed since the last record (reported with the next one)."""
    return sum(gate._log._suppressed.values())


def test_rejections_are_logged_rate_limited(gate, encoder, caplog) -> None:
    primed(gate, encoder)
    bad = bytearray(encoder.wheel_speed(0.0, 1.0).data)
    bad[0] ^= 1
    with caplog.at_level(logging.WARNING, logger="roadest_can.protocol.gate"):
        for i in range(3000):  # 3 s of bad frames at 1 kHz
            gate.process(frame(bad, t_s=0.005 + 0.001 * i))
    assert gate.rejections[R.CRC_MISMATCH] == 3000
    assert len(caplog.records) == 3
    assert "crc_mismatch" in caplog.records[0].getMessage()
    suppressed = [
        re.search(r"\((\d+) similar suppressed\)", r.getMessage()) for r in caplog.records
    ]
    assert suppressed[0] is None
    assert sum(int(m.group(1)) for m in suppressed[1:] if m) + 3 == 3000 - suppressed_tail(gate)
