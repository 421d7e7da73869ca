"""``roadest-can score``'s books of the gateway's RoadEstimate cycles (received + skipped) when
EstimatorStatus's 8-bit ``overruns`` count wraps between two status frames: a gateway stalled
for more than 255 cycles sends no status frame during the stall."""

from __future__ import annotations

import itertools

import can
import pytest

from roadest_can.commands.score import ScoreCollector
from roadest_can.gateway.assembly import build_core
from roadest_can.gateway.config import load_gateway_config
from roadest_can.protocol.codec import STATUS_COUNT_MODULUS, Encoder
from roadest_can.protocol.dbc import frame_id

T0_S = 1_700_000_000.0
ESTIMATE_ID = frame_id("RoadEstimate")
STATUS_ID = frame_id("EstimatorStatus")


def run_gateway(stalls: dict[int, float], ticks: int = 3_000) -> tuple[list[can.Message], int]:
    """The real core at 1 kHz on a steady wheel; at tick ``k`` of ``stalls`` the loop stalls
    for that many seconds (no tick, so nothing sent). Its frames, timed by their tick, and the
    core's own count of skipped RoadEstimate cycles."""
    core, enc = build_core(load_gateway_config()), Encoder()
    frames: list[can.Message] = []
    t = T0_S
    for k in range(ticks):
        core.on_frame(enc.wheel_torque(t, -1.5))
        core.on_frame(enc.wheel_speed(t, 100.0))
        t += 0.001 + stalls.get(k, 0.0)
        for message in core.tick(t):
            message.timestamp = t
            frames.append(message)
    return frames, core.stats().estimates_skipped


def books(frames: list[can.Message]) -> dict[str, float]:
    collector = ScoreCollector()
    for frame in frames:
        collector.add(frame)
    return collector.output_accounting()


@pytest.mark.parametrize("stall_s", [0.5, 2.6, 3.0, 6.0])
def test_a_stall_longer_than_the_counter_is_counted_whole(stall_s: float) -> None:
    frames, skipped = run_gateway({1_000: stall_s, 2_000: 0.035})
    assert skipped == round(stall_s / 0.010) + 2  # the stall's cycles and the 35 ms hiccup's 3
    assert books(frames)["skipped"] == skipped
    # the status frames' differences modulo 256 alone miss the wraps (what the books were)
    counts = [int(m.data[4]) for m in frames if m.arbitration_id == STATUS_ID]
    by_difference = sum((b - a) % STATUS_COUNT_MODULUS for a, b in itertools.pairwise(counts))
    assert (by_difference != skipped) == (stall_s > 2.55)


def test_the_unwrapped_books_balance_with_frames_lost_on_the_way() -> None:
    """RoadEstimates that the receiver missed (a full socket queue) do not add a wrap: the
    books are out by what was lost, not by a multiple of 256."""
    frames, skipped = run_gateway({1_500: 3.0})
    estimates = [k for k, m in enumerate(frames) if m.arbitration_id == ESTIMATE_ID]
    lost = set(estimates[100:200])  # 100 consecutive RoadEstimates, 1 s of them
    kept = [m for k, m in enumerate(frames) if k not in lost]
    result = books(kept)
    assert result["skipped"] == skipped
    cycles = result["span_s"] / 0.010
    assert abs(result["received"] + len(lost) + result["skipped"] - cycles) <= 1
