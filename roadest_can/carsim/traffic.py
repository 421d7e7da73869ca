"""All frames of a car run in time order: the car's sensors, its foreign traffic, the truth.

Each message is periodic at its rate (``bus`` of the scenario; the foreign ones at the car's rates
from ``configs/traffic/<name>.yaml``, made from the real recording by
``scripts/car_traffic_from_log.py``), with a phase drawn from the seed. A frame due at ``t`` is
stamped ``t`` (foreign frames with up to 0.2 ms of seeded jitter, as the ECUs of a real bus,
kept within the plant step so the frames stay in time order) and
carries the state of the last plant step at or before ``t`` (at most 0.5 ms old). The same
generator feeds ``--log`` (as fast as it goes) and the real-time player.
"""

from __future__ import annotations

import heapq
import math
from collections.abc import Iterator
from dataclasses import dataclass

import can

from roadest_can.carsim import frames as fr
from roadest_can.carsim.run import PLANT_STEP_S, CarRun, Snapshot
from roadest_can.carsim.scenario import CarScenario
from roadest_can.errors import ConfigError
from roadest_can.resources import config_path
from roadest_can.typed_config import build, load_yaml
from roadest_can.vehicle.profile import VehicleProfile

FOREIGN_JITTER_S = 2e-4  #: s, largest jitter of a foreign frame's timestamp


@dataclass(frozen=True)
class ForeignMessage:
    id: int  #: 11-bit frame id
    period_ms: float  #: ms, the car's cycle time
    data: str  #: hex payload, sent unchanged

    def __post_init__(self) -> None:
        if not 0 <= self.id <= 0x7FF:
            raise ConfigError("traffic", "id", f"{self.id:#x} is not an 11-bit id")
        if not self.period_ms > 0:
            raise ConfigError("traffic", "period_ms", "must be > 0")
        try:
            payload = bytes.fromhex(self.data)
        except ValueError:
            raise ConfigError("traffic", "data", f"{self.data!r} is not hex") from None
        if len(payload) > 8:
            raise ConfigError("traffic", "data", "more than 8 bytes")


@dataclass(frozen=True)
class ForeignTraffic:
    messages: tuple[ForeignMessage, ...]


def load_foreign_traffic(name: str) -> ForeignTraffic:
    """``configs/traffic/<name>.yaml``."""
    path = config_path(f"traffic/{name}.yaml")
    return build(ForeignTraffic, load_yaml(path), path)


def car_streams(scenario: CarScenario) -> list[tuple[int, float]]:
    """(frame id, period s) of the frames the simulator computes."""
    bus = scenario.bus
    streams = [
        (fr.WHEEL_SPEEDS_ID, 1.0 / bus.wheel_speeds_hz),
        (fr.KINEMATICS_ID, 1.0 / bus.kinematics_hz),
        (fr.BRAKE_MODULE_ID, 1.0 / bus.brake_module_hz),
        (fr.SPEED_ID, 1.0 / bus.speed_hz),
        (fr.SIM_TRUTH_ID, 1.0 / bus.truth_hz),
        (fr.SIM_TRUTH_CAR_ID, 1.0 / bus.truth_hz),
        (fr.SIM_TRUTH_TYRE_ID, 1.0 / bus.truth_hz),
    ]
    if bus.drive_force:
        streams.append((fr.ENG2F41_ID, 1.0 / bus.drive_force_hz))
    return streams


def generate(
    scenario: CarScenario,
    profile: VehicleProfile,
    start_time_s: float = 0.0,
    channel: str = "vcan0",
    run: CarRun | None = None,
) -> Iterator[can.Message]:
    """The frames of ``scenario`` driven with ``profile``, timestamps from ``start_time_s``."""
    run = run or CarRun(scenario, profile)
    rng = run.rngs["traffic"]
    builder = fr.CarFrames(run, run.rngs["sensors"])
    foreign = (
        load_foreign_traffic(scenario.bus.foreign_traffic).messages
        if scenario.bus.foreign_traffic
        else ()
    )
    # (due s, tie-break, frame id, period s, static payload or None)
    heap: list[tuple[float, int, int, float, bytes | None]] = []
    ours = car_streams(scenario)
    for seq, (frame_id, period) in enumerate(ours):
        heap.append((float(rng.uniform(0.0, period)), seq, frame_id, period, None))
    for j, msg in enumerate(foreign):
        period = msg.period_ms / 1000.0
        due = float(rng.uniform(0.0, period))
        heap.append((due, len(ours) + j, msg.id, period, bytes.fromhex(msg.data)))
    heapq.heapify(heap)
    n_steps = int(math.floor(scenario.duration_s / PLANT_STEP_S + 1e-9))
    for k in range(n_steps + 1):
        t = k * PLANT_STEP_S
        t_next = t + PLANT_STEP_S
        snap: Snapshot | None = None
        batch: list[can.Message] = []
        while heap and heap[0][0] < t_next and heap[0][0] <= scenario.duration_s:
            due, seq, frame_id, period, static = heapq.heappop(heap)
            if static is None:
                heapq.heappush(heap, (due + period, seq, frame_id, period, static))
                if builder.dropped(frame_id, due):
                    continue
                snap = snap or run.snapshot()
                data = builder.builders[frame_id](snap)
                stamp = due
            else:
                heapq.heappush(heap, (due + period, seq, frame_id, period, static))
                data = static
                stamp = due + float(rng.uniform(0.0, min(FOREIGN_JITTER_S, t_next - due)))
            batch.append(
                can.Message(
                    timestamp=start_time_s + stamp,
                    arbitration_id=frame_id,
                    is_extended_id=False,
                    data=data,
                    channel=channel,
                )
            )
        batch.sort(key=lambda m: m.timestamp)
        yield from batch
        if k < n_steps:
            run.advance()
