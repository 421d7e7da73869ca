"""Derive the foreign-traffic table of the four-wheel virtual ECU from a real candump log.

    python scripts/car_traffic_from_log.py data/rav4_2019/*.candump.log can0 \
        > configs/traffic/rav4_2019.yaml

For each id on the channel: its DLC, its first payload and its period on the car. The shared
recording was converted from a logger that kept only part of the frames (0xAA, 80 Hz on the car,
appears at about 31 Hz), so the periods in the log are not the car's. The fraction kept is
estimated as the median of (rate in the log / rate on the car) over the messages whose rates on
the car are known (openpilot's Toyota car interface checks them at these rates), and every other
period is the log's period times that fraction, snapped to the nearest usual cycle time.
"""

from __future__ import annotations

import math
import statistics
import sys
from collections import defaultdict

from roadest_can.canlog import iter_log

#: Hz on the car (openpilot selfdrive/car/toyota/carstate.py: CANParser message checks)
KNOWN_HZ = {
    0xAA: 80.0,
    0x25: 80.0,
    0x226: 40.0,
    0x260: 50.0,
    0x262: 25.0,
    0x1C4: 42.0,
    0x1D2: 33.0,
    0x1D3: 33.0,
}
#: ms, the cycle times a period is snapped to
CYCLES_MS = (10, 12.5, 20, 25, 30, 40, 50, 100, 200, 250, 500, 1000, 2000, 5000)
#: ids the virtual ECU writes itself (from its physics), left out of the table
SIMULATED = {
    0xAA: "WHEEL_SPEEDS",
    0x24: "KINEMATICS",
    0xB4: "SPEED",
    0x226: "BRAKE_MODULE",
    0x77: "ENG2F41",
}


def main() -> int:
    path, channel = sys.argv[1], sys.argv[2]
    stamps: dict[int, list[float]] = defaultdict(list)
    payload: dict[int, bytes] = {}
    for frame in iter_log(path):
        if frame.channel != channel or frame.is_extended_id:
            continue
        stamps[frame.arbitration_id].append(frame.timestamp)
        payload.setdefault(frame.arbitration_id, bytes(frame.data))
    t0 = min(s[0] for s in stamps.values())
    t1 = max(s[-1] for s in stamps.values())
    span = t1 - t0
    kept = statistics.median(len(stamps[i]) / span / hz for i, hz in KNOWN_HZ.items())
    print(
        f"# Foreign traffic of the 2019 RAV4's powertrain bus ({channel} of {path.split('/')[-1]})"
    )
    print(
        "# made by scripts/car_traffic_from_log.py (see its docstring for the method): the log kept"
    )
    print(f"# {kept:.3f} of the frames (median over the ids of known rate); periods are the car's.")
    print("# period_ms: the car's cycle; data: the first payload in the log (sent unchanged).")
    for frame_id in sorted(SIMULATED):
        if frame_id in stamps:
            est = 1000.0 / (len(stamps[frame_id]) / span / kept)
            print(
                f"# simulated, not listed: {frame_id:#05x} {SIMULATED[frame_id]} "
                f"(estimated period {est:.1f} ms)"
            )
    print("messages:")
    for frame_id in sorted(stamps):
        if frame_id in SIMULATED:
            continue
        n = len(stamps[frame_id])
        if frame_id in KNOWN_HZ:
            period = 1000.0 / KNOWN_HZ[frame_id]
        else:
            est = 1000.0 * span * kept / max(n, 1)
            period = min(CYCLES_MS, key=lambda c: abs(math.log(c / est)))
        print(
            f"  - {{id: {frame_id:#05x}, period_ms: {period:g}, data: "
            f'"{payload[frame_id].hex().upper()}"}}  # {n} in the log'
        )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
