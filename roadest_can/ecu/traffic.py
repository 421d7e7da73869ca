"""The virtual ECU's traffic: the plant integrated step by step, its frames in time order.

One generator serves both modes: the real-time player sends each frame at its time, the log
writer writes them as fast as it can. The plant advances on a fixed base step (the scenario's
sample period, at most 1 ms) with the scenario's torque and theta held over each step (the same
zero-order hold as :func:`roadest_can.physics.simulator.simulate`); WheelSpeed (with the
scenario's measurement noise), WheelTorque and SimTruth go out at their own rates, on the first
base step at or after they are due.
"""

from __future__ import annotations

import math
from collections.abc import Iterator
from dataclasses import dataclass, field

import can
import numpy as np

from roadest_can.ecu.faults import FaultConfig, FaultInjector
from roadest_can.physics.params import VehicleParams
from roadest_can.physics.scenario import Scenario
from roadest_can.physics.simulator import WheelPlant
from roadest_can.protocol.codec import Encoder
from roadest_can.protocol.dbc import cycle_time_s, frame_id

#: the messages of dbc/roadest.dbc that foreign traffic must not use
OUR_MESSAGES = ("WheelSpeed", "WheelTorque", "RoadEstimate", "EstimatorStatus", "SimTruth")


def _sim_truth_rate_hz() -> float:
    return 1.0 / cycle_time_s("SimTruth")


@dataclass(frozen=True)
class TrafficConfig:
    input_rate_hz: float | None = None  #: WheelSpeed/WheelTorque rate (None: the scenario's)
    #: SimTruth rate (default: its GenMsgCycleTime in dbc/roadest.dbc)
    truth_rate_hz: float = field(default_factory=_sim_truth_rate_hz)
    start_time_s: float = 0.0  #: timestamp of t = 0 (logs); real time adds the wall clock
    channel: str = "vcan0"
    #: the WheelTorque signal reads this times the plant's torque (a miscalibrated sensor;
    #: ``scripts/calibration_sweep.py``), 1: exact
    torque_scale: float = 1.0


class _Stream:
    """A periodic output: due at ``k * period`` (to within a base step)."""

    def __init__(self, period_s: float) -> None:
        self.period_s = period_s
        self.next_s = 0.0

    def due(self, t_s: float, tolerance_s: float) -> bool:
        if t_s + tolerance_s < self.next_s:
            return False
        self.next_s += self.period_s
        if self.next_s <= t_s:  # never fall behind by more than one period
            self.next_s = t_s + self.period_s
        return True


def generate(
    scenario: Scenario,
    params: VehicleParams,
    traffic: TrafficConfig | None = None,
    faults: FaultConfig | None = None,
    injector: FaultInjector | None = None,
) -> Iterator[can.Message]:
    """All frames of a scenario run, in time order (timestamps from ``start_time_s``)."""
    traffic = traffic or TrafficConfig()
    injector = injector or FaultInjector(faults or FaultConfig())
    encoder = Encoder()
    wheel_speed_id, wheel_torque_id = frame_id("WheelSpeed"), frame_id("WheelTorque")
    our_ids = {frame_id(name) for name in OUR_MESSAGES}
    rate = traffic.input_rate_hz or scenario.rate_hz
    base_dt = 1.0 / max(scenario.rate_hz, rate, 1000.0)
    n_steps = int(math.floor(scenario.duration_s / base_dt + 1e-9))
    v0, w0, z0 = scenario.initial_state(params)
    plant = WheelPlant(params, v0, w0, z0, theta0=scenario.theta_at(0.0))
    rng = np.random.default_rng(scenario.seed)
    noise_std = math.sqrt(scenario.noise_variance)
    speed, torque, truth = (
        _Stream(1.0 / rate),
        _Stream(1.0 / rate),
        _Stream(1.0 / traffic.truth_rate_hz),
    )
    tol = 0.5 * base_dt
    t0 = traffic.start_time_s
    chan = traffic.channel
    frozen_omega: float | None = None
    for k in range(n_steps + 1):
        t = k * base_dt
        stamp = t0 + t
        v, omega, z = plant.state
        u = scenario.torque_at(t)
        theta = scenario.theta_at(t)
        if torque.due(t, tol):
            msg = encoder.wheel_torque(stamp, u * traffic.torque_scale)
            data = injector.apply(wheel_torque_id, msg.data)
            if data is not None:
                yield _frame(stamp, wheel_torque_id, data, chan)
        if speed.due(t, tol):
            y = omega + noise_std * rng.standard_normal() if noise_std else omega
            if injector.frozen(t):
                frozen_omega = y if frozen_omega is None else frozen_omega
                y = frozen_omega
                injector.counts.frozen += 1
            msg = encoder.wheel_speed(stamp, y)
            data = injector.apply(wheel_speed_id, msg.data)
            if data is not None:
                yield _frame(stamp, wheel_speed_id, data, chan)
        if truth.due(t, tol):
            msg = encoder.sim_truth(stamp, theta, v, z)
            msg.channel = chan
            yield msg
        for foreign_id, payload in injector.foreign_frames(base_dt, our_ids):
            yield _frame(stamp, foreign_id, payload, chan)
        if k < n_steps:
            plant.advance(base_dt, u, theta)


def _frame(t_s: float, frame_id: int, data: bytes | bytearray, channel: str) -> can.Message:
    return can.Message(
        timestamp=t_s, arbitration_id=frame_id, is_extended_id=False, data=data, channel=channel
    )
