"""Where a car log's replay spends its CPU: each part of the vehicle path timed alone.

    .venv/bin/python benchmarks/profile_vehicle_replay.py [LOG]

LOG defaults to the four-wheel ECU's ``car_dry_to_wet`` (written to benchmarks/out/ by
``roadest-can ecu`` when missing). Replayed with the RAV4 map and compact_suv on the default
config, as ``benchmarks/vehicle_bench.py`` does. Prints ``time.process_time`` seconds (best of 3)
of: the whole ``replay``; building the core (DBC included); reading the log with the id filter;
the gate alone; the vehicle estimator over the log's samples with its default config, without
the theta grid's update and without theta at all (``theta_update_s`` and ``min_speed_m_s`` set
out of reach: the differences are the grid's and the theta path's cost); and, per call, the
status of an estimate, its two frames, EstimatorStatus, the candump line and an empty tick.
The estimator variants are for timing only (their numbers differ from the product's).
"""

from __future__ import annotations

import logging
import subprocess
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from benchmarks.common import OUT_DIR, ROOT  # noqa: E402
from roadest_can.canlog import format_line, iter_log  # noqa: E402
from roadest_can.frame import Frame  # noqa: E402
from roadest_can.gateway.assembly import build_core  # noqa: E402
from roadest_can.gateway.config import load_gateway_config  # noqa: E402
from roadest_can.gateway.core import estimator_status_frame, road_estimate_frame  # noqa: E402
from roadest_can.gateway.daemon import apply_vehicle_flags  # noqa: E402
from roadest_can.protocol.kinds import InputKind  # noqa: E402
from roadest_can.replay import replay  # noqa: E402
from roadest_can.vehicle.estimator import (  # noqa: E402
    WHEEL_KIND,
    VehicleEkfConfig,
    VehicleEstimator,
    VehicleInputs,
)
from roadest_can.vehicle.profile import Wheel  # noqa: E402

MAP = ROOT / "configs" / "signal_maps" / "toyota_rav4_2019.yaml"
KIND_WHEEL = {kind: wheel for wheel, kind in WHEEL_KIND.items()}


def best(fn: Callable[[], Any], repeat: int = 3) -> float:
    times = []
    for _ in range(repeat):
        started = time.process_time()
        fn()
        times.append(time.process_time() - started)
    return min(times)


Step = tuple[float, dict[Wheel, float], VehicleInputs]


def estimator_steps(gate: Any, frames: list[Frame]) -> list[Step]:
    """The vehicle estimator's steps of ``frames`` as the core makes them (one a wheel-speed
    frame; the other inputs held from their last frame, without the core's freshness rule)."""
    samples = [s for s in map(gate.process, frames) if s is not None]
    samples.sort(key=lambda s: s.t_s)
    steps = []
    held: dict[InputKind, float] = {}
    for sample in samples:
        wheels = {KIND_WHEEL[k]: v for k, v in sample.values.items() if k in KIND_WHEEL}
        held.update({k: v for k, v in sample.values.items() if k not in KIND_WHEEL})
        pressed = held.get(InputKind.BRAKE_PRESSED)
        inputs = VehicleInputs(accel_m_s2=held.get(InputKind.ACCEL_X),
                               brake_pressed=None if pressed is None else pressed != 0.0,
                               brake_pressure=held.get(InputKind.BRAKE_PRESSURE))  # fmt: skip
        if wheels:
            steps.append((sample.t_s, wheels, inputs))
    return steps


def main() -> None:
    logging.disable(logging.WARNING)
    OUT_DIR.mkdir(parents=True, exist_ok=True)
    log = Path(sys.argv[1]) if len(sys.argv) > 1 else OUT_DIR / "car_dry_to_wet.log"
    if not log.exists():
        subprocess.run([sys.executable, "-m", "roadest_can", "ecu", "--scenario",
                        "car_dry_to_wet", "--log", str(log)], check=True)  # fmt: skip
    config = apply_vehicle_flags(load_gateway_config(), "compact_suv", str(MAP))
    out = OUT_DIR / "profile_vehicle_out.log"
    print(f"replay: {best(lambda: replay(log, out, config)):.3f} s")
    print(f"build_core: {best(lambda: build_core(config)):.3f} s")
    core = build_core(config)
    ids = {int(f["can_id"]) for f in core.gate.can_filters()}
    print(f"read with the id filter: {best(lambda: sum(1 for _ in iter_log(log, ids))):.3f} s")
    frames = list(iter_log(log, ids))

    gates = [build_core(config).gate for _ in range(3)]  # built outside the timing

    def gate() -> None:
        fresh = gates.pop()
        for frame in frames:
            fresh.process(frame)

    print(f"gate ({len(frames)} frames): {best(gate):.3f} s")
    steps = estimator_steps(core.gate, frames)
    variants = {
        "default": VehicleEkfConfig(),
        "without the grid update": VehicleEkfConfig(theta_update_s=1e9),
        "without theta": VehicleEkfConfig(min_speed_m_s=1e9),
    }
    for label, cfg in variants.items():

        def run(cfg: VehicleEkfConfig = cfg) -> None:
            est = VehicleEstimator(core.profile, cfg)
            for t_s, wheels, inputs in steps:
                est.step(t_s, wheels, inputs)

        print(f"estimator {label} ({len(steps)} steps): {best(run):.3f} s")
    # per-call costs of the outputs, on a core fed half the log
    fed = build_core(config)
    for frame in frames[: len(frames) // 2]:
        fed.on_frame(frame)
    t_s = frames[len(frames) // 2 - 1].timestamp
    fed.tick(t_s)
    estimate, condition = fed._estimate(t_s)
    enc = fed.encoder
    msg = road_estimate_frame(enc, estimate)
    calls: dict[str, Callable[[], Any]] = {
        "status of an estimate": lambda: fed._estimate(t_s),
        "RoadEstimate frame": lambda: road_estimate_frame(enc, estimate),
        "RoadCondition frame": lambda: enc.road_condition(
            t_s,
            condition.road_class.value,
            condition.confidence,
            condition.theta_age_s,
            condition.tyre_force_n,
            condition.slip_driven,
        ),  # fmt: skip
        "EstimatorStatus frame": lambda: estimator_status_frame(enc, t_s, fed.gate, estimate, 0),
        "candump line": lambda: format_line(msg, "can0"),
    }
    n = 6000
    for label, call in calls.items():

        def repeat(call: Callable[[], Any] = call) -> None:
            for _ in range(n):
                call()

        print(f"{label}: {1e6 * best(repeat) / n:.1f} us")


if __name__ == "__main__":
    main()
