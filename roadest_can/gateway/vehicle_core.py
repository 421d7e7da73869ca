"""The gateway core of a vehicle map: per-wheel inputs in, the vehicle estimator, frames out.

The same contract as :class:`~roadest_can.gateway.core.GatewayCore` (``on_frame``, ``tick``,
``last``, ``snapshot``/``restore``, the counters the daemon reads), so the live daemon and replay
run it unchanged. Wheel-speed frames are estimator steps at their own timestamps; the other
inputs (acceleration, brake, drive force) are held from their last frame while fresh. Every
speed, force and slip uses the selected :class:`~roadest_can.vehicle.profile.VehicleProfile`.

Status (``docs/vehicle.md``): SENSOR_TIMEOUT while the wheel speeds are stale; DEGRADED while a
mapped wheel or the accelerometer is missing, dropped or implausible, the brake signal is stuck,
the force likelihood does not fit (windowed NIS) or theta rests on a limit of the profile's
range; LOW_EXCITATION while slip and force cannot tell the road classes apart (theta and class
are then the last confident ones, with their age); CONVERGING while excited but not yet
confident; OK otherwise.
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass
from typing import Any

import can

from roadest_can.errors import InvalidInputError
from roadest_can.estimators.kinds import EstimatorKind
from roadest_can.frame import Frame
from roadest_can.gateway.config import OutputConfig
from roadest_can.gateway.core import (
    DUE_TOLERANCE_S,
    CoreStats,
    Estimate,
    OutputSchedule,
    as_fd,
    carry_gate_counts,
    core_stats,
    estimator_status_frame,
    road_estimate_frame,
)
from roadest_can.protocol.codec import Encoder
from roadest_can.protocol.gate import RejectReason
from roadest_can.protocol.kinds import InputKind
from roadest_can.protocol.ratelimit import RateLimitedLog
from roadest_can.protocol.status import Status, worst
from roadest_can.protocol.vehicle_gate import VehicleGate, VehicleSample
from roadest_can.vehicle.estimator import WHEEL_KIND, VehicleEstimator, VehicleInputs
from roadest_can.vehicle.profile import VehicleProfile, Wheel
from roadest_can.vehicle.road_class import RoadClass, classify_theta

log = logging.getLogger(__name__)

KIND_WHEEL = {kind: wheel for wheel, kind in WHEEL_KIND.items()}
#: s a wheel may be missing from the frames (fault bit, range) before the status says DEGRADED
WHEEL_MISSING_S = 0.5


@dataclass(frozen=True)
class RoadCondition:
    """What goes into RoadCondition (0x302) and the extra CSV columns of replay."""

    road_class: RoadClass
    confidence: float
    theta_age_s: float
    tyre_force_n: float
    slip_driven: float
    nis: float
    degraded: tuple[str, ...] = ()  #: why the status is DEGRADED (empty otherwise)


class VehicleCore:
    """Vehicle gate + vehicle estimator + output scheduling, driven by explicit time."""

    csv_extra_fields = (
        "road_class",
        "confidence",
        "theta_age_s",
        "tyre_force_n",
        "slip_driven",
        "nis",
        "degraded",
    )

    def __init__(
        self,
        gate: VehicleGate,
        estimator: VehicleEstimator,
        profile: VehicleProfile,
        outputs: OutputConfig,
        encoder: Encoder | None = None,
    ) -> None:
        self.gate = gate
        self.estimator = estimator
        self.profile = profile
        self.outputs = outputs
        self.encoder = encoder or Encoder()
        self._pending: list[VehicleSample] = []
        #: ends of the batches of _pending that ticks left out would have applied apart
        self._batch_ends: list[int] = []
        self._inputs = VehicleInputs()
        self._input_t: dict[InputKind, float] = {}
        self._wheel_seen: dict[Wheel, float] = {}
        self._t_start: float | None = None
        self.estimates = OutputSchedule(outputs.road_estimate_period_s)
        self.status_frames = OutputSchedule(outputs.estimator_status_period_s)
        lo, hi = profile.theta_range
        self._held_theta = min(max(1.0, lo), hi)
        self._held_class = classify_theta(self._held_theta, profile.tyre.mu_s)
        self._held_since: float | None = None
        self._counted = (0, 0, 0)
        self._misfit: tuple[float, list[str]] | None = None
        self.estimator_errors = 0
        self.restarts = 0
        self._link_healthy = True
        self.last: Estimate | None = None
        self.last_condition: RoadCondition | None = None
        self.status_seconds: dict[Status, float] = dict.fromkeys(Status, 0.0)
        self._last_tick_s: float | None = None
        self._warn = RateLimitedLog(log, 5.0)
        driven = estimator.driven_wheels
        #: m, the radius that turns the driven axle's slip into omega (RoadEstimate)
        self._r_driven_m = profile.wheel_radius(driven[0] if driven else Wheel.FL)

    # -- counters (the GatewayCore contract) ------------------------------------------------------
    def stats(self) -> CoreStats:
        return core_stats(self.gate, self.estimates, self.restarts, self.estimator_errors)

    def carry_over(self, previous: VehicleCore) -> None:
        """Continue from ``previous`` (a config reload): counters, schedules, the held theta."""
        snapshot = previous.snapshot()
        if snapshot is not None:
            self.restore(snapshot)
        carry_gate_counts(self.gate, previous.gate)
        self.estimator_errors = previous.estimator_errors
        self.restarts = previous.restarts
        self.estimates.continue_from(previous.estimates)
        self.status_frames.continue_from(previous.status_frames)

    def discontinuity(self) -> None:
        """The time line of the input broke (replay: a gap longer than its limit, or time going
        back): samples not yet applied are dropped, speed and bias start over (the road's
        posterior and the radius calibration stay), the inputs count as never seen, and the
        output schedules start again at the next tick. Counters and the held theta stay."""
        self._pending = []
        self._batch_ends = []
        self._input_t = {}
        self._wheel_seen = {}
        self._last_tick_s = None
        self.estimator.restart_keeping_road()
        self.gate.restart()
        self.restart_outputs()

    def restart_outputs(self) -> None:
        """Re-anchor the output schedules at the next tick (the daemon's wall clock stepped)."""
        self.estimates.restart()
        self.status_frames.restart()

    # -- state file -------------------------------------------------------------------------------
    def restore(self, snapshot: dict[str, Any]) -> None:
        """Start from a saved estimate: its confident theta is held until the next one."""
        if snapshot.get("kind") == EstimatorKind.VEHICLE_EKF.value:
            lo, hi = self.profile.theta_range
            self._held_theta = min(max(float(snapshot["theta"]), lo), hi)
            self._held_class = classify_theta(self._held_theta, self.profile.tyre.mu_s)

    def snapshot(self) -> dict[str, Any] | None:
        return {"kind": EstimatorKind.VEHICLE_EKF.value, "theta": self._held_theta}

    # -- input ------------------------------------------------------------------------------------
    def on_frame(self, frame: can.Message | Frame) -> None:
        sample = self.gate.process(frame)
        if sample is not None:
            self._pending.append(sample)

    # -- tick -------------------------------------------------------------------------------------
    def tick(self, t_s: float, link_healthy: bool = True) -> list[can.Message]:
        """Run the estimator on the samples up to ``t_s``; return the frames due at ``t_s``.

        ``link_healthy``: the bus link's health (the daemon's): while down, DEGRADED."""
        self._link_healthy = link_healthy
        pending = self._pending
        if pending:
            self._pending = []
            ends, self._batch_ends = self._batch_ends, []
            if any(pending[k].t_s < pending[k - 1].t_s for k in range(1, len(pending))):
                pending = _sorted_batches(pending, ends)
            for sample in pending:
                self._apply(sample)
            self._count_estimator_rejections(t_s)
        out: list[can.Message] = []
        if not pending and _before(t_s, self.estimates) and _before(t_s, self.status_frames):
            return out  # the loop runs faster than the outputs: nothing to do in this tick
        if self._last_tick_s is not None and self.last is not None:
            self.status_seconds[self.last.status] += t_s - self._last_tick_s
        self._last_tick_s = t_s
        if self.estimates.due(t_s):
            estimate, condition = self._estimate(t_s)
            self.last, self.last_condition = estimate, condition
            out.append(road_estimate_frame(self.encoder, estimate))
            out.append(
                self.encoder.road_condition(
                    t_s,
                    condition.road_class.value,
                    condition.confidence,
                    condition.theta_age_s,
                    condition.tyre_force_n,
                    condition.slip_driven,
                )
            )
        if self.status_frames.due(t_s):
            out.append(
                estimator_status_frame(
                    self.encoder, t_s, self.gate, self.last, self.estimates.skipped
                )
            )
        if self.outputs.fd:
            as_fd(out)
        return out

    def quiet_until(self) -> float:
        """s: a tick before this time does nothing that a later tick would not do the same (no
        output is due before it; samples waiting are applied at their own timestamps by the
        next tick that runs, in the order they came). Replay leaves such ticks out. -inf while
        a schedule is not anchored (every tick counts)."""
        first = self.estimates._anchor_s
        second = self.status_frames._anchor_s
        if first is None or second is None:
            return -math.inf
        return min(
            first + self.estimates._index * self.estimates.period_s,
            second + self.status_frames._index * self.status_frames.period_s,
        )

    def close_batch(self) -> None:
        """Ticks were left out here (replay, :meth:`quiet_until`): the samples so far are one
        tick's, sorted apart from the later ones as that tick would have."""
        n = len(self._pending)
        if n and (not self._batch_ends or self._batch_ends[-1] != n):
            self._batch_ends.append(n)

    def csv_extra(self) -> list[str]:
        c = self.last_condition
        if c is None:
            return [""] * len(self.csv_extra_fields)
        return [
            c.road_class.name,
            f"{c.confidence:.4f}",
            f"{c.theta_age_s:.3f}",
            f"{c.tyre_force_n:.1f}",
            f"{c.slip_driven:.6f}",
            f"{c.nis:.3f}",
            ";".join(c.degraded),
        ]

    # -- internals --------------------------------------------------------------------------------
    def _apply(self, sample: VehicleSample) -> None:
        values = sample.values
        t_s = sample.t_s
        if self._t_start is None:
            self._t_start = t_s
        wheels: dict[Wheel, float] = {}
        for kind, value in values.items():
            wheel = KIND_WHEEL.get(kind)
            if wheel is not None:
                wheels[wheel] = value
                self._wheel_seen[wheel] = t_s
            else:
                self._input_t[kind] = t_s
                if kind is InputKind.ACCEL_X:
                    self._inputs.accel_m_s2 = value
                elif kind is InputKind.DRIVE_FORCE or kind is InputKind.DRIVE_TORQUE:
                    # a torque at the wheels (signal x ratio) becomes a force at the driven radius
                    if kind is InputKind.DRIVE_TORQUE:
                        value /= self.profile.wheel_radius(self.estimator.driven_wheels[0])
                    self._inputs.drive_force_n = value
                elif kind is InputKind.BRAKE_PRESSED:
                    self._inputs.brake_pressed = value != 0.0
                elif kind is InputKind.BRAKE_PRESSURE:
                    self._inputs.brake_pressure = value
        if not wheels:
            return
        inputs = self._fresh_inputs(t_s)
        try:
            if self.estimator.t_s is not None and t_s - self.estimator.t_s > self.outputs.max_gap_s:
                self.restarts += 1  # a long gap: speed and calibration start over, theta is kept
                self.estimator.restart_keeping_road()
            self.estimator.step(t_s, wheels, inputs)
        except InvalidInputError as exc:
            self.estimator_errors += 1
            self._warn.warning("estimator", t_s, "vehicle estimator rejected an input: %s", exc)

    def _fresh_inputs(self, t_s: float) -> VehicleInputs:
        gate = self.gate
        src = self._inputs
        return VehicleInputs(
            accel_m_s2=src.accel_m_s2 if gate.fresh(InputKind.ACCEL_X, t_s) else None,
            drive_force_n=src.drive_force_n
            if gate.fresh(InputKind.DRIVE_FORCE, t_s) or gate.fresh(InputKind.DRIVE_TORQUE, t_s)
            else None,
            brake_pressed=src.brake_pressed if gate.fresh(InputKind.BRAKE_PRESSED, t_s) else None,
            brake_pressure=src.brake_pressure
            if gate.fresh(InputKind.BRAKE_PRESSURE, t_s)
            else None,
        )

    def _count_estimator_rejections(self, t_s: float) -> None:
        c = self.estimator.counters
        now = (c.innovation_rejects, c.implausible_accel, c.brake_stuck)
        for reason, new, old in zip(
            (RejectReason.INNOVATION, RejectReason.IMPLAUSIBLE, RejectReason.STUCK),
            now,
            self._counted,
            strict=True,
        ):
            if new > old:
                self.gate.rejections[reason] += new - old
                self._warn.warning(reason, t_s, "vehicle input %s (%d so far)", reason.value, new)
        self._counted = now

    def degraded_reasons(self, t_s: float) -> list[str]:
        """Why the inputs are not all usable at ``t_s`` (empty: they are)."""
        gate = self.gate
        est = self.estimator
        reasons = []
        if not self._link_healthy:
            reasons.append("bus")
        for kind in gate.wheel_kinds:  # a mapped wheel missing (fault bit, range, absent) too long
            seen = self._wheel_seen.get(KIND_WHEEL[kind])
            if seen is None or t_s - seen > WHEEL_MISSING_S:
                reasons.append(f"{kind} missing")
        if not gate.has(InputKind.ACCEL_X):
            reasons.append("no accel_x")
        elif not gate.fresh(InputKind.ACCEL_X, t_s):
            reasons.append("accel_x stale")
        elif not est.accel_ok:
            reasons.append("accel_x implausible")
        if not est.brake_signal_ok:
            reasons.append("brake signal stuck")
        misfit = []
        if not est.model_fits:
            misfit.append("model misfit (NIS)")
        if est.at_limit:
            misfit.append("theta at a range limit")
        if est.nuisance_at_limit:
            misfit.append("tyre stiffness or slip offset at a range limit")
        if misfit:  # a model that did not fit this car a moment ago is not trusted at once
            self._misfit = (t_s, misfit)
        elif self._misfit is not None and t_s - self._misfit[0] <= est.config.misfit_hold_s:
            misfit = [f"{m} (held)" for m in self._misfit[1]]
        return reasons + misfit

    def _input_status(self, t_s: float, reasons: list[str]) -> Status:
        if not any(self.gate.fresh(k, t_s) for k in self.gate.wheel_kinds):
            return Status.SENSOR_TIMEOUT
        return Status.DEGRADED if reasons else Status.OK

    def _estimate(self, t_s: float) -> tuple[Estimate, RoadCondition]:
        est = self.estimator
        profile = self.profile
        all_reasons = self.degraded_reasons(t_s)
        input_status = self._input_status(t_s, all_reasons)
        if not est._started:
            status = worst(input_status, Status.CONVERGING)
        else:
            if not est.excited(t_s) or est.dry_unproven():
                excitation = Status.LOW_EXCITATION
            elif est.evidence_stale() or not est.class_settled():
                excitation = Status.CONVERGING
            else:
                excitation = Status.OK
            status = worst(input_status, excitation)
        if status is Status.OK:
            self._held_theta = est.theta_of_class
            self._held_class = est.road_class
            self._held_since = t_s
        theta = self._held_theta
        since = self._held_since if self._held_since is not None else self._t_start
        age = t_s - since if since is not None else 0.0
        driven = list(est.driven_wheels)
        slip = sum(est.wheels[w].slip for w in driven) / len(driven) if driven else 0.0
        v = est.v_m_s
        omega = v * (1.0 + slip) / self._r_driven_m
        force = est.force_n
        values = (theta, v, force, slip, omega)
        if not all(math.isfinite(q) for q in values):
            status = Status.FAULT
            theta, v, force, slip, omega = (q if math.isfinite(q) else 0.0 for q in values)
        estimate = Estimate(
            t_s,
            theta,
            est.theta_std,
            profile.mu_max(theta),
            v,
            omega,
            force,
            slip,
            0.0,
            status,
        )
        reasons = tuple(all_reasons) if status is Status.DEGRADED else ()
        condition = RoadCondition(
            self._held_class, est.confidence, age, force, slip, est.nis_mean, reasons
        )
        return estimate, condition


def _before(t_s: float, schedule: OutputSchedule) -> bool:
    """``t_s`` is clearly before the schedule's next deadline (nothing due; the schedule is
    left untouched: it is anchored, time did not go back, and ``due`` would say False)."""
    anchor = schedule._anchor_s
    if anchor is None or t_s < schedule._last_tick_s:
        return False
    return t_s - (anchor + schedule._index * schedule.period_s) + DUE_TOLERANCE_S < 0.0


def _sorted_batches(pending: list[VehicleSample], ends: list[int]) -> list[VehicleSample]:
    """``pending`` in time order within each batch (``ends``: where the batches before the last
    end), the batches in their order: what one tick per batch would have applied."""
    out: list[VehicleSample] = []
    start = 0
    for end in [*ends, len(pending)]:
        batch = pending[start:end]
        if any(batch[k].t_s < batch[k - 1].t_s for k in range(1, len(batch))):
            batch.sort(key=lambda s: s.t_s)
        out += batch
        start = end
    return out
