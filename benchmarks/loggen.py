"""A long candump log, fast: the paper scenario's frames tiled end to end.

The virtual ECU integrates the plant at about 25k frames/s (five minutes for an hour at 1 kHz), so
the benchmark runs it once for the 12 s paper scenario and repeats that run with shifted
timestamps. Each message's E2E counter goes on counting across the tiles and its CRC is recomputed
for the new counter, so the gate accepts every frame of the long log as it does the original.
"""

from __future__ import annotations

import math
from pathlib import Path

from benchmarks.common import paper_frames
from roadest_can.protocol.e2e import default_data_id, protect

#: us between the end of a tile and the start of the next: longer than the gateway's max_gap_s
#: (0.5 s), so each tile is a new drive and the filter restarts (a 1 ms seam would splice the end
#: of one run onto the start of the next and drive theta to its bound)
TILE_GAP_US = 600_000


def write_log(path: Path, duration_s: float, channel: str = "vcan0") -> dict[str, float]:
    """Write at least ``duration_s`` of frames (gaps not counted) to ``path``; returns the frame
    count, the log's duration (gaps included) and the number of tiles."""
    frames = paper_frames()
    stamps_us = [round(m.timestamp * 1e6) for m in frames]
    data_us = stamps_us[-1] - stamps_us[0]
    tile_us = data_us + TILE_GAP_US
    tiles = max(1, math.ceil(duration_s * 1e6 / data_us))
    ids = [m.arbitration_id for m in frames]
    heads = [f"{i:03X}" for i in ids]
    per_id: dict[int, int] = {}
    index_in_id = []
    for i in ids:
        index_in_id.append(per_id.get(i, 0))
        per_id[i] = per_id.get(i, 0) + 1
    # payload text per counter offset (tile k shifts message i's counter by k * per_id[i])
    variants: dict[tuple[int, int], str] = {}

    def payload(j: int, offset: int) -> str:
        key = (j, offset)
        text = variants.get(key)
        if text is None:
            data = frames[j].data
            counter = (index_in_id[j] + offset) % 16
            text = bytes(protect(data, counter, default_data_id(ids[j]))).hex().upper()
            variants[key] = text
        return text

    count = 0
    path.parent.mkdir(parents=True, exist_ok=True)
    with path.open("w", encoding="ascii", buffering=1 << 20) as out:
        for k in range(tiles):
            shift = k * tile_us
            lines = []
            for j, stamp in enumerate(stamps_us):
                t_us = stamp + shift
                offset = (k * per_id[ids[j]]) % 16
                lines.append(
                    f"({t_us // 1_000_000}.{t_us % 1_000_000:06d}) {channel} "
                    f"{heads[j]}#{payload(j, offset)}\n"
                )
            out.write("".join(lines))
            count += len(lines)
    return {"frames": count, "duration_s": (tiles * tile_us - TILE_GAP_US) / 1e6, "tiles": tiles}
