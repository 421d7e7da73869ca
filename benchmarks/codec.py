"""Figure 2: gating (decode + E2E check) of WheelSpeed and encoding of RoadEstimate, against bare
cantools ``decode``/``encode`` of the same frames and values.

The gate figure is the whole ``InputGate.process`` (CRC, decode, timestamp, counter, range and
freshness, the sample built); its decoded values must equal cantools' on every frame. The encode
figure is ``Encoder.road_estimate`` (range check, encode, counter, CRC, ``can.Message``) against
``cantools`` ``encode`` alone; its payloads must equal cantools' encode + E2E protection.
"""

from __future__ import annotations

from typing import Any

from cantools.autosar.end_to_end import compute_profile2_crc

from benchmarks.common import paper_frames, ratio, side_by_side
from roadest_can.protocol.codec import Encoder
from roadest_can.protocol.dbc import roadest_db
from roadest_can.protocol.gate_builder import roadest_gate
from roadest_can.protocol.status import Status

GATE_TARGET = 1.5  #: gating may cost at most 1.5x bare cantools decode


def _estimate_values(n: int) -> list[tuple[float, float, float, float, float, float, Status]]:
    """Deterministic RoadEstimate inputs across the signal ranges."""
    rows = []
    for k in range(n):
        a = (k * 0.6180339887) % 1.0
        rows.append((k * 0.01, 1.0 + 2.0 * a, 1.2 - 0.5 * a, 30.0 * a, 80.0 * a - 40.0,
                     0.4 * a - 0.2, Status(k % 6)))  # fmt: skip
    return rows


def run(quick: bool) -> dict[str, Any]:
    db = roadest_db()
    speed = db.get_message_by_name("WheelSpeed")
    road = db.get_message_by_name("RoadEstimate")
    frames = [m for m in paper_frames() if m.arbitration_id == speed.frame_id]
    if quick:
        frames = frames[:2000]
    payloads = [bytes(m.data) for m in frames]
    repeat = 3 if quick else 7

    gates = [roadest_gate() for _ in range(4 * repeat)]  # fresh state per run, built untimed

    def gate_all() -> None:
        process = gates.pop().process
        for msg in frames:
            process(msg)

    def cantools_decode_all() -> None:
        decode = speed.decode
        for data in payloads:
            decode(data, decode_choices=False)

    rows = _estimate_values(len(frames) // 10)
    raw_values = [
        {"crc": 0, "counter": k % 16, "status": float(s), "theta": th, "mu_max": mu,
         "v_est": v, "friction_force": f, "slip": sl}
        for k, (_, th, mu, v, f, sl, s) in enumerate(rows)
    ]  # fmt: skip

    enc = Encoder()

    def encode_all() -> None:
        for row in rows:
            enc.road_estimate(*row)

    def cantools_encode_all() -> None:
        encode = road.encode
        for values in raw_values:
            encode(values, scaling=True, padding=False, strict=True)

    best = side_by_side(
        {"gate": gate_all, "cantools_decode": cantools_decode_all,
         "encode": encode_all, "cantools_encode": cantools_encode_all},
        repeat,
    )  # fmt: skip
    gate_us = 1e6 * best["gate"] / len(frames)
    decode_us = 1e6 * best["cantools_decode"] / len(frames)
    encode_us = 1e6 * best["encode"] / len(rows)
    ct_encode_us = 1e6 * best["cantools_encode"] / len(rows)
    check = agreement(frames, rows)
    return {
        "frames": len(frames),
        "gate_wheel_speed_us": gate_us,
        "cantools_decode_us": decode_us,
        "gate_ratio_to_cantools_decode": ratio(gate_us, decode_us),
        "encode_road_estimate_us": encode_us,
        "cantools_encode_us": ct_encode_us,
        "encode_ratio_to_cantools_encode": ratio(encode_us, ct_encode_us),
        "agreement": check,
        "target": "gate <= 1.5x bare cantools decode",
        "target_met": gate_us <= GATE_TARGET * decode_us,
    }


def agreement(frames: list[Any], rows: list[Any]) -> dict[str, int]:
    """Fast paths against cantools: decoded values of every frame, encoded payloads of every row."""
    db = roadest_db()
    speed = db.get_message_by_name("WheelSpeed")
    road = db.get_message_by_name("RoadEstimate")
    gate = roadest_gate()
    decode_mismatch = 0
    for msg in frames:
        sample = gate.process(msg)
        expected = speed.decode(bytes(msg.data), decode_choices=False)["omega"]
        if sample is None or sample.value != expected:
            decode_mismatch += 1
    encode_mismatch = 0
    enc = Encoder()
    for k, row in enumerate(rows):
        msg = enc.road_estimate(*row)
        t, th, mu, v, f, sl, s = row
        values = {"crc": 0, "counter": k % 16, "status": float(s), "theta": th, "mu_max": mu,
                  "v_est": v, "friction_force": f, "slip": sl}  # fmt: skip
        payload = bytearray(road.encode(values, scaling=True, padding=False, strict=True))
        payload[0] = compute_profile2_crc(bytes(payload), road.frame_id & 0xFF) or 0
        if bytes(msg.data) != bytes(payload):
            encode_mismatch += 1
    return {"decode_mismatches": decode_mismatch, "encode_mismatches": encode_mismatch}
