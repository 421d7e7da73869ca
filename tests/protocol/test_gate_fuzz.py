"""Hypothesis fuzzing: random ids, lengths, payloads and flags never raise and never let a bad
frame through or change state."""

from __future__ import annotations

import math
import os

import can
from conftest import DATA  # noqa: I001  (the test directory is on sys.path)
from hypothesis import given, settings
from hypothesis import strategies as st

from roadest_can.protocol import (
    InputGate,
    RejectReason,
    load_signal_map,
    roadest_gate,
    signal_map_gate,
)
from roadest_can.protocol.e2e import profile2_crc

INPUT_IDS = (0x100, 0x101)


def state(gate: InputGate) -> list:
    return [(i.freshness.last_t_s, tuple(i.freshness._intervals)) for i in gate._inputs.values()]


SPECIAL_TIMES = (math.nan, math.inf, -math.inf, -1.0, 0.0, 1e-9, 1e308)
INTERESTING_IDS = INPUT_IDS + (0xAA, 0x2C1)


def frames_from(blob: bytes) -> list[can.Message]:
    """Cut a byte string into frames (as a fuzzing data provider does): hypothesis shrinks bytes.

    Per frame: id selector (4 bytes), flags (1), length (1), DLC (1), time step (2), payload.
    Flags: ``f % 16`` picks one oddity (0 extended, 1 remote, 2 error frame, 3 CAN FD, 4 DLC that
    differs from the length; otherwise a classic data frame); ``f >= 64`` writes a valid CRC and
    ``f >= 128`` also the next counter of that id, so the frames reach the deeper checks.
    """
    out = []
    pos = 0
    t_s = 0.0
    next_counter: dict[int, int] = {}
    while pos + 9 <= len(blob):
        head = blob[pos : pos + 9]
        pos += 9
        selector = int.from_bytes(head[0:4], "little")
        flags = head[4]
        oddity = flags % 16
        extended = oddity == 0
        if selector % 4:
            frame_id = INTERESTING_IDS[selector % len(INTERESTING_IDS)]
        else:
            frame_id = (selector >> 2) & (0x1FFFFFFF if extended else 0x7FF)
        length = (5, 8, head[5] % 65)[head[5] % 3]
        payload = bytearray(blob[pos : pos + length])
        pos += length
        if len(payload) >= 2 and flags >= 128:
            counter = next_counter.get(frame_id, payload[1] & 0x0F)
            payload[1] = (payload[1] & 0xF0) | counter
            next_counter[frame_id] = (counter + 1) % 16
        if len(payload) >= 2 and flags >= 64:
            payload[0] = profile2_crc(payload, frame_id & 0xFF)
        step = int.from_bytes(head[7:9], "little")
        if step >= 0xFF00:
            t_s = SPECIAL_TIMES[step % len(SPECIAL_TIMES)]
        else:
            t_s = (t_s if math.isfinite(t_s) else 0.0) + step * 1e-6
        out.append(
            can.Message(
                timestamp=t_s,
                arbitration_id=frame_id,
                is_extended_id=extended,
                is_remote_frame=oddity == 1,
                is_error_frame=oddity == 2,
                is_fd=oddity == 3,
                dlc=head[6] % 65 if oddity == 4 else len(payload),
                data=payload,
                check=False,
            )
        )
    return out


ROADEST = roadest_gate()
MAPPED = signal_map_gate(load_signal_map(DATA / "production_style.yaml"))


# 1,000 examples of at least 10 frames each (an 800-byte string, at most 73 bytes a frame) give
# over 10,000 fuzzed frames; `make fuzz` (ROADEST_FUZZ_EXAMPLES=10000) runs 10,000 examples, random.
FUZZ_EXAMPLES = int(os.environ.get("ROADEST_FUZZ_EXAMPLES", "0"))


@settings(max_examples=FUZZ_EXAMPLES or 1_000, deadline=None, derandomize=not FUZZ_EXAMPLES)
@given(st.binary(min_size=800, max_size=1600))
def test_fuzzed_frames_never_raise_and_bad_ones_change_nothing(blob: bytes) -> None:
    frames = frames_from(blob)
    assert len(frames) >= 10
    for msg in frames:
        check_one(msg)


def check_one(msg: can.Message) -> None:
    for gate in (ROADEST, MAPPED):
        before = state(gate)
        counts = (gate.accepted, gate.ignored, gate.rejected)
        timestamps = gate.rejections[RejectReason.TIMESTAMP]
        sample = gate.process(msg)
        after = (gate.accepted, gate.ignored, gate.rejected)
        assert sum(after) == sum(counts) + 1  # every frame is counted exactly once
        if sample is None:
            assert gate.accepted == counts[0]
            if gate.rejections[RejectReason.TIMESTAMP] == timestamps + 1:
                continue  # may restart the input when the clock stepped back (see the gate)
            assert state(gate) == before
            continue
        inp = gate._inputs[msg.arbitration_id]
        assert not (msg.is_error_frame or msg.is_remote_frame or msg.is_fd or msg.is_extended_id)
        assert len(msg.data) == msg.dlc == inp.length
        assert math.isfinite(sample.value) and math.isfinite(sample.t_s)
        assert sample.t_s == msg.timestamp
        if gate is ROADEST:
            assert msg.data[0] == profile2_crc(msg.data, msg.arbitration_id & 0xFF)
            low, high = (-100, 400) if sample.kind == "omega" else (-800, 800)
            assert low <= sample.value <= high


def test_fuzz_reached_every_stage() -> None:
    """Runs after the fuzz test (file order): the frames reached acceptance and each stage."""
    if ROADEST.accepted + ROADEST.rejected == 0:  # pragma: no cover - run on its own
        import pytest

        pytest.skip("needs the fuzz test of this module to run first")
    assert ROADEST.accepted > 0 and MAPPED.ignored > 0
    reached = {reason for reason, n in ROADEST.rejections.items() if n}
    expected = {"crc_mismatch", "wrong_dlc", "fd_mismatch", "remote_frame", "error_frame"}
    expected |= {"counter_repeated", "counter_jump", "out_of_range", "timestamp"}
    assert expected <= {r.value for r in reached}
