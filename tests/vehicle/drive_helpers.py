"""Run the gateway's VehicleCore over a simulated drive in the RAV4 bus layout."""

from __future__ import annotations

import collections
import math
from collections.abc import Callable
from dataclasses import dataclass, field

from rav4_bus import MAP, Rav4Bus

from roadest_can.experiments.car_drive import DriveSample, drive
from roadest_can.gateway.assembly import build_core
from roadest_can.gateway.config import load_gateway_config
from roadest_can.gateway.daemon import apply_vehicle_flags
from roadest_can.gateway.vehicle_core import VehicleCore
from roadest_can.protocol.status import Status
from roadest_can.vehicle.profile import load_vehicle_profile
from roadest_can.vehicle.road_class import classify_theta

PROFILE = load_vehicle_profile("compact_suv")


def cycle(t_s: float) -> float:
    """2 s cruise, 4 s at +1.5 m/s^2, 3 s cruise, 3 s braking at -2.5 m/s^2, repeated."""
    phase = t_s % 14.0
    if phase < 2.0:
        return 0.0
    if phase < 6.0:
        return 1.5
    if phase < 9.0:
        return 0.0
    return -2.5 if phase < 12.0 else 0.0


@dataclass
class Run:
    core: VehicleCore
    rows: list[tuple[float, Status, str, float, float]] = field(default_factory=list)
    #: (t, status, road class, v_est, true v)

    def count(self) -> collections.Counter[tuple[str, str]]:
        return collections.Counter((s.name, c) for _, s, c, _, _ in self.rows)


def run_core(
    theta: float,
    duration_s: float,
    seed: int = 0,
    frames: Callable[[Rav4Bus, DriveSample], list] | None = None,
    **drive_kw: float,
) -> Run:
    core = build_core(apply_vehicle_flags(load_gateway_config(), "compact_suv", str(MAP)))
    assert isinstance(core, VehicleCore)
    bus = Rav4Bus()
    run = Run(core)
    next_tick = 0.0
    v_true = 0.0
    for sample in drive(PROFILE, cycle, lambda t: theta, duration_s, seed=seed, **drive_kw):
        for frame in frames(bus, sample) if frames else bus.frames(sample):
            core.on_frame(frame)
        v_true = sample.v_m_s
        while next_tick <= sample.t_s:
            core.tick(next_tick)
            est, cond = core.last, core.last_condition
            assert est is not None and cond is not None
            run.rows.append((next_tick, est.status, cond.road_class.name, est.v_est_m_s, v_true))
            next_tick += 0.01
            values = (est.theta, est.v_est_m_s, est.friction_force_n, est.slip, cond.confidence)
            assert all(math.isfinite(value) for value in values)
            if est.status is Status.OK:  # RoadEstimate's theta and RoadCondition's class agree
                assert classify_theta(est.theta, PROFILE.tyre.mu_s).name == cond.road_class.name
    return run
