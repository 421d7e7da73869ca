"""Issue 16 item 9: a wheel's fault bit, a wheel missing, an implausible acceleration, a stuck
brake signal: counted, status DEGRADED, no NaN, the other wheels still used."""

from __future__ import annotations

import math

import pytest
from drive_helpers import run_core
from rav4_bus import Rav4Bus

from roadest_can.experiments.car_drive import DriveSample
from roadest_can.protocol.gate import RejectReason
from roadest_can.protocol.status import Status
from roadest_can.vehicle.profile import Wheel


def _v_rms(run) -> float:  # type: ignore[no-untyped-def]
    rel = [(v - vt) / vt for _, _, _, v, vt in run.rows if vt > 1.0]
    return math.sqrt(sum(r * r for r in rel) / len(rel))


def test_fault_bit_on_one_wheel() -> None:
    def frames(bus: Rav4Bus, s: DriveSample) -> list:
        faults = frozenset({Wheel.RL}) if s.t_s > 4.0 else frozenset()
        return list(bus.frames(s, faults=faults))

    run = run_core(1.0, 12.0, frames=frames)
    assert run.core.gate.rejections[RejectReason.WHEEL_FAULT] > 0
    late = [s for t, s, *_ in run.rows if t > 5.0]
    assert late and all(s is Status.DEGRADED for s in late)
    assert "wheel_rl missing" in run.core.last_condition.degraded
    assert _v_rms(run) < 0.01  # the other reference wheel still gives the speed


def test_one_wheel_never_sent() -> None:
    def frames(bus: Rav4Bus, s: DriveSample) -> list:
        out = list(bus.frames(s))
        wheels = bus.db.get_message_by_name("WHEEL_SPEEDS")
        decoded = wheels.decode(out[0].data)
        decoded["WHEEL_SPEED_FR_FAULT"] = 1  # the ABS ECU flags a broken sensor on every frame
        out[0] = bus.encode("WHEEL_SPEEDS", s.t_s, dict(decoded))
        return out

    run = run_core(1.0, 8.0, frames=frames)
    assert all(s is Status.DEGRADED for t, s, *_ in run.rows if t > 1.0)
    assert _v_rms(run) < 0.01


def test_implausible_acceleration() -> None:
    def frames(bus: Rav4Bus, s: DriveSample) -> list:
        accel = 9.0 if 3.0 < s.t_s < 5.0 else None  # in range, but not what the wheels do
        return list(bus.frames(s, accel_m_s2=accel))

    run = run_core(1.0, 8.0, frames=frames)
    assert run.core.gate.rejections[RejectReason.IMPLAUSIBLE] > 0
    during = [s for t, s, *_ in run.rows if 3.2 < t < 5.0]
    assert during and all(s is Status.DEGRADED for s in during)
    assert _v_rms(run) < 0.01


@pytest.mark.parametrize("seed", [0, 1])
def test_brake_signal_stuck_on(seed: int) -> None:
    def frames(bus: Rav4Bus, s: DriveSample) -> list:
        return list(bus.frames(s, brake_pressed=True))  # pressed all the time, also accelerating

    run = run_core(1.0, 8.0, seed=seed, frames=frames)
    assert run.core.gate.rejections[RejectReason.STUCK] >= 1
    accel_phase = [s for t, s, *_ in run.rows if 3.5 < t < 6.0]
    assert accel_phase and all(s is Status.DEGRADED for s in accel_phase)
