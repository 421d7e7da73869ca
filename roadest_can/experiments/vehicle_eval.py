"""The vehicle estimator on a four-wheel ECU run, scored in process (no replay, no encoding).

What ``roadest-can ecu`` + ``roadest-can replay --merge`` + ``roadest-can score`` measure, on the
same :class:`~roadest_can.gateway.vehicle_core.VehicleCore` and the same
:class:`~roadest_can.scoring.CarScorer`, without writing logs or encoding the output frames:
fast enough for the calibration sweep (``scripts/vehicle_calibration_sweep.py``) and the tests.
The estimator may be given a profile other than the simulator's (a calibration error).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Iterable, Iterator
from dataclasses import dataclass, field

import can

from roadest_can.carsim.scenario import CarScenario
from roadest_can.carsim.traffic import generate
from roadest_can.gateway.config import OutputConfig
from roadest_can.gateway.vehicle_core import VehicleCore
from roadest_can.protocol.codec import decode_frame
from roadest_can.protocol.dbc import cycle_time_s, frame_id
from roadest_can.protocol.signal_map import VehicleSignalMap, load_any_signal_map
from roadest_can.protocol.status import Status
from roadest_can.protocol.vehicle_gate import VehicleGate
from roadest_can.resources import data_root
from roadest_can.scoring import CarEstimate, CarScore, CarScorer, CarTruth
from roadest_can.vehicle.estimator import WHEEL_KIND, VehicleEkfConfig, VehicleEstimator
from roadest_can.vehicle.profile import VehicleProfile

RAV4_MAP = data_root() / "configs" / "signal_maps" / "toyota_rav4_2019.yaml"
TRUTH_CAR_ID = frame_id("SimTruthCar")
TRUTH_TYRE_ID = frame_id("SimTruthTyre")
OUTPUT_PERIOD_S = cycle_time_s("RoadEstimate")  #: the gateway's default OutputConfig's period


@dataclass
class CarEval:
    """A run's score and the status seconds of its estimates."""

    score: CarScore
    status_s: dict[str, float] = field(default_factory=dict)
    #: seconds of DEGRADED by reason (a "(held)" reason counted as its own)
    degraded_s: dict[str, float] = field(default_factory=dict)
    #: (t, status, class code, true class code) per estimate: for the tests' own checks
    trace: list[tuple[float, Status, int, int]] = field(default_factory=list)
    #: the core after the run (its estimator's radius ratios, counters, posterior)
    core: VehicleCore | None = None


def car_frames(
    scenario: CarScenario, profile: VehicleProfile, foreign: bool = False
) -> list[can.Message]:
    """The run's frames (the car's own and the truth; the foreign traffic only if asked)."""
    if not foreign:
        scenario = dataclasses.replace(
            scenario, bus=dataclasses.replace(scenario.bus, foreign_traffic=None)
        )
    return list(generate(scenario, profile))


def evaluate(
    frames: Iterable[can.Message],
    profile: VehicleProfile,
    config: VehicleEkfConfig | None = None,
    signal_map: VehicleSignalMap | None = None,
) -> CarEval:
    """Run the vehicle core with ``profile`` (the estimator's belief) over ``frames``."""
    smap = signal_map or load_any_signal_map(RAV4_MAP)
    assert isinstance(smap, VehicleSignalMap)
    radius = {kind: profile.wheel_radius(wheel) for wheel, kind in WHEEL_KIND.items()}
    core = VehicleCore(
        VehicleGate(smap, radius.__getitem__),
        VehicleEstimator(profile, config),
        profile,
        OutputConfig(),
    )
    scorer = CarScorer()
    result = CarEval(score=scorer.score())
    excited = False
    truth_class = 0
    next_tick: float | None = None
    first_truth = last_truth = None
    for frame in _sorted(frames):
        t = frame.timestamp
        if next_tick is None:
            next_tick = t
        while next_tick <= t:
            core.tick(next_tick)
            est, cond = core.last, core.last_condition
            if est is not None and cond is not None and first_truth is not None:
                ok = est.status is Status.OK
                code = cond.road_class.value
                scorer.add_estimate(next_tick, CarEstimate(ok, code, est.v_est_m_s))
                name = est.status.name
                result.status_s[name] = result.status_s.get(name, 0.0) + OUTPUT_PERIOD_S
                for reason in cond.degraded:
                    key = reason.replace(" (held)", "")
                    result.degraded_s[key] = result.degraded_s.get(key, 0.0) + OUTPUT_PERIOD_S
                result.trace.append((next_tick, est.status, code, truth_class))
            next_tick += OUTPUT_PERIOD_S
        if frame.arbitration_id == TRUTH_TYRE_ID:
            excited = bool(decode_frame(frame)[1]["excited"])
        elif frame.arbitration_id == TRUTH_CAR_ID:
            values = decode_frame(frame)[1]
            truth_class = int(values["road_class"])
            scorer.add_truth(t, CarTruth(truth_class, values["v_fine"], excited))
            first_truth = t if first_truth is None else first_truth
            last_truth = t
        else:
            core.on_frame(frame)
    result.score = scorer.score(first_truth, last_truth)
    result.core = core
    return result


def _sorted(frames: Iterable[can.Message]) -> Iterator[can.Message]:
    yield from sorted(frames, key=lambda m: m.timestamp) if isinstance(frames, list) else frames
