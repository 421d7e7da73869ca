"""The gateway core: frames in, estimator ticks, RoadEstimate/EstimatorStatus frames out.

Shared unchanged by the live daemon and by replay; they differ only in where frames and time come
from. No clock, no bus: ``on_frame(frame)`` gates a received frame (its ``timestamp`` is its
time), ``tick(t_s)`` runs the estimator up to ``t_s`` and returns the frames due at ``t_s``.

Within a tick, accepted samples are applied in time order at their own timestamps: a torque
sample first propagates the model to its time with the previous torque and then replaces it, a
wheel-speed sample is an EKF measurement update at its time; the tick then predicts towards
``t_s`` (a tick without new samples only predicts), but not past the newest sample's time, so a
frame that reaches the live loop a little after its timestamp is still applied at its own time and
live and replay run the filter on the same sample times. The estimator runs only while both
inputs are fresh: if wheel speed or torque goes stale, the filter stops (theta held at its last
value) and the status says why. After an *outage* (an input silent for longer than its freshness
timeout and ``OutputConfig.outage_s``: frames dropped, a CRC burst) the filter's states were
predicted without that input: the estimator holds theta while the returning measurements pull
them back (:meth:`GatewayCore._after_outage`), and until theta is observable again and its
standard deviation under ``converged_theta_std`` the status is CONVERGING and the published theta
is the one of before the outage, so a restart never shows as a swing of an "OK" theta. That end
is decided after each wheel-speed update, on the filter's own state, so a live loop that ticks late
or skips cycles publishes the same thetas as replay (only the status is judged at the tick). After a
gap longer than ``OutputConfig.max_gap_s`` the filter restarts from the held theta alone.
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass, field
from typing import Any, Final, Protocol

import can

from roadest_can.errors import InvalidInputError
from roadest_can.estimators.base import Estimator
from roadest_can.estimators.consistency import ConsistencyMonitor
from roadest_can.estimators.interface import DiagnosedEstimator
from roadest_can.frame import Frame
from roadest_can.gateway.config import OutputConfig
from roadest_can.kernels.lugre import LugreConstants, linearise
from roadest_can.physics.params import VehicleParams
from roadest_can.pickling import reduce_dataclass
from roadest_can.protocol.codec import Encoder
from roadest_can.protocol.gate import InputGate, InputSample, RejectReason
from roadest_can.protocol.kinds import InputKind
from roadest_can.protocol.ratelimit import RateLimitedLog
from roadest_can.protocol.status import Status

log = logging.getLogger(__name__)

#: the two inputs, as module constants (compiled: C statics, not an attribute look-up per sample)
_OMEGA: Final = InputKind.OMEGA
_TORQUE: Final = InputKind.TORQUE

#: m/s, floor of the reference speed of the slip ratio (as the plant's)
SLIP_SPEED_FLOOR_M_S = 1e-3
#: s; a tick this close before an output's deadline is on it. Tick times are floats of about
#: 1.7e9 s (wall clock), whose spacing is 2.4e-7 s: grids computed two ways differ by a few of
#: those. A tenth of the shortest loop period (10 kHz), so it never moves an output a tick early.
DUE_TOLERANCE_S = 1e-5


@dataclass(frozen=True)
class Estimate:
    """What goes into RoadEstimate (and the CSV of replay)."""

    t_s: float
    theta: float
    theta_std: float
    mu_max: float
    v_est_m_s: float
    omega_est_rad_s: float
    friction_force_n: float
    slip: float
    innovation: float
    status: Status

    def __reduce__(self) -> tuple[Any, tuple[Any, ...]]:
        return reduce_dataclass(self)  # compiled: pickle through __init__


class OutputSchedule:
    """The deadlines ``anchor + n*period`` of one periodic output, and what became of each.

    The rule under load: a tick sends the output once if one or more of its deadlines have
    passed since the last tick; deadlines that passed with no tick of their own (the loop ran
    late) are not sent late, as a burst of stale frames, but counted in :attr:`skipped`. So
    every deadline up to the last tick is either sent or skipped:
    ``sent + skipped == deadlines``, whatever the load. The grid is anchored at the first tick
    and computed by multiplication (no drift); time going backwards re-anchors it.
    """

    def __init__(self, period_s: float) -> None:
        self.period_s = period_s
        self.sent = 0  #: deadlines sent
        self.skipped = 0  #: deadlines passed without a tick of their own (not sent)
        self._anchor_s: float | None = None
        self._index = 0  # the next deadline is anchor + index * period
        self._last_tick_s = -math.inf

    def restart(self) -> None:
        """Anchor the grid at the next tick again (a clock step or a gap in a log: the time
        between is not time the loop ran late)."""
        self._anchor_s = None

    def continue_from(self, previous: OutputSchedule) -> None:
        """Take over ``previous``'s counts, and its grid if the period is the same."""
        self.sent, self.skipped = previous.sent, previous.skipped
        if previous.period_s == self.period_s:
            self._anchor_s, self._index = previous._anchor_s, previous._index
            self._last_tick_s = previous._last_tick_s

    def due(self, t_s: float) -> bool:
        """Whether the output goes out in the tick at ``t_s`` (counts it sent, and any skipped)."""
        if self._anchor_s is None or t_s < self._last_tick_s:
            self._anchor_s = t_s
            self._index = 0
        self._last_tick_s = t_s
        late_s = t_s - (self._anchor_s + self._index * self.period_s) + DUE_TOLERANCE_S
        if late_s < 0.0:
            return False
        passed = int(late_s // self.period_s) + 1  # deadlines at or before t_s
        self._index += passed
        self.sent += 1
        self.skipped += passed - 1
        return True


class GateCounts(Protocol):
    """The counters every input gate keeps (InputGate, VehicleGate)."""

    accepted: int
    ignored: int
    rejections: dict[RejectReason, int]


def core_stats(
    gate: GateCounts,
    estimates: OutputSchedule,
    restarts: int,
    estimator_errors: int,
    monitor: ConsistencyMonitor | None = None,
) -> CoreStats:
    """The :class:`CoreStats` of a core (either kind) from its gate and its counters."""
    failures = {} if monitor is None else {c.value: n for c, n in monitor.failures.items() if n}
    return CoreStats(
        accepted=gate.accepted,
        ignored=gate.ignored,
        rejections={r.value: n for r, n in gate.rejections.items() if n},
        estimates_sent=estimates.sent,
        estimates_skipped=estimates.skipped,
        restarts=restarts,
        estimator_errors=estimator_errors,
        inconsistencies=failures,
    )


def carry_gate_counts(gate: GateCounts, previous: GateCounts) -> None:
    """A reload's new gate goes on counting from the old one's totals."""
    gate.accepted = previous.accepted
    gate.ignored = previous.ignored
    for reason, count in previous.rejections.items():
        gate.rejections[reason] = count


class RejectionGroups(Protocol):
    def rejections_by_group(self) -> dict[str, int]: ...


def road_estimate_frame(encoder: Encoder, estimate: Estimate) -> can.Message:
    """The RoadEstimate frame of ``estimate`` (either kind of core)."""
    return encoder.road_estimate(
        estimate.t_s,
        estimate.theta,
        estimate.mu_max,
        estimate.v_est_m_s,
        estimate.friction_force_n,
        estimate.slip,
        estimate.status,
    )


def estimator_status_frame(
    encoder: Encoder, t_s: float, gate: RejectionGroups, last: Estimate | None, skipped: int
) -> can.Message:
    """The EstimatorStatus frame at ``t_s``: the last estimate's health, the gate's rejections
    by group, the RoadEstimate cycles skipped (either kind of core)."""
    groups = gate.rejections_by_group()
    return encoder.estimator_status(
        t_s,
        last.theta_std if last is not None else 0.0,
        last.innovation if last is not None else 0.0,
        groups["format"],
        groups["e2e"],
        groups["value"],
        skipped,
    )


def as_fd(frames: list[can.Message]) -> None:
    """Mark our frames CAN FD with bit-rate switch (``outputs.fd``)."""
    for msg in frames:
        msg.is_fd = True
        msg.bitrate_switch = True


@dataclass(frozen=True)
class CoreStats:
    """The core's counters since start (carried over a reload): what the daemon's stats line,
    the replay summary and EstimatorStatus report."""

    accepted: int  #: input frames accepted by the gate
    ignored: int  #: frames of ids the gate does not use
    rejections: dict[str, int]  #: rejected frames by reason (RejectReason values), nonzero only
    estimates_sent: int  #: RoadEstimate frames sent
    estimates_skipped: int  #: RoadEstimate deadlines skipped because the loop ran late
    restarts: int  #: filter (re)starts
    estimator_errors: int  #: inputs the estimator refused
    #: times the consistency monitor found the model not fitting, by check (Inconsistency
    #: values), nonzero only
    inconsistencies: dict[str, int] = field(default_factory=dict)

    def __reduce__(self) -> tuple[Any, tuple[Any, ...]]:
        return reduce_dataclass(self)  # compiled: pickle through __init__


class GatewayCore:
    """Input gate + estimator + output scheduling, driven by explicit time."""

    def __init__(
        self,
        gate: InputGate,
        estimator: Estimator,
        params: VehicleParams,
        outputs: OutputConfig,
        encoder: Encoder | None = None,
        monitor: ConsistencyMonitor | None = None,
    ) -> None:
        self.gate = gate
        self.estimator = estimator
        #: innovation statistics and theta's range (None: the status does not look at them)
        self.monitor = monitor
        #: the estimator, if it reports its innovation statistics (gate, NIS)
        self._diagnosed = estimator if isinstance(estimator, DiagnosedEstimator) else None
        self.params = params
        self._tyre = LugreConstants(params)  # the tyre-force read-out's model
        self.outputs = outputs
        self.encoder = encoder or Encoder()
        self._pending: list[InputSample] = []
        self._running = False  # the estimator has been reset and both inputs are fresh
        self._torque_nm = 0.0
        self._torque_seen = False
        self._omega_rad_s: float | None = None
        self._newest_sample_s = -math.inf  # time of the newest accepted sample
        self._last_omega_s = -math.inf  # time of the last wheel-speed sample
        self._last_torque_s = -math.inf  # time of the last torque sample
        self._settling = False  # after an outage: CONVERGING, theta held, until converged again
        self._held_theta: float | None = None  # restored from a state file or held on a gap
        self.estimates = OutputSchedule(outputs.road_estimate_period_s)
        self.status_frames = OutputSchedule(outputs.estimator_status_period_s)
        self.estimator_errors = 0
        self.restarts = 0
        self._link_healthy = True
        self.last: Estimate | None = None
        self._restore_snapshot: dict[str, Any] | None = None
        self._warn = RateLimitedLog(log, 5.0)

    # -- counters -------------------------------------------------------------------------------
    def stats(self) -> CoreStats:
        return core_stats(
            self.gate, self.estimates, self.restarts, self.estimator_errors, self.monitor
        )

    def carry_over(self, previous: GatewayCore) -> None:
        """Continue from ``previous`` (a config reload): its estimate, its counters, and its
        output schedules, so that totals stay totals since start and no deadline is lost."""
        snapshot = previous.snapshot()
        if snapshot is not None:
            self.restore(snapshot)
        carry_gate_counts(self.gate, previous.gate)
        self.estimator_errors = previous.estimator_errors
        self.restarts = previous.restarts
        if self.monitor is not None and previous.monitor is not None:
            self.monitor.failures = dict(previous.monitor.failures)
        self.estimates.continue_from(previous.estimates)
        self.status_frames.continue_from(previous.status_frames)
        self.last = previous.last

    def restart_outputs(self) -> None:
        """Re-anchor the output schedules at the next tick (the daemon's wall clock stepped)."""
        self.estimates.restart()
        self.status_frames.restart()

    # -- state file -------------------------------------------------------------------------------
    def restore(self, snapshot: dict[str, Any]) -> None:
        """Start from a saved estimate: its theta (and variance) seed the filter's first reset."""
        self._held_theta = float(snapshot["theta"])
        self._restore_snapshot = snapshot

    def snapshot(self) -> dict[str, Any] | None:
        if self._running:
            return self.estimator.snapshot()
        return self._restore_snapshot

    # -- input ------------------------------------------------------------------------------------
    def on_frame(self, frame: can.Message | Frame) -> None:
        """Gate one received frame: a ``can.Message``, or replay's cheaper ``Frame``."""
        sample = self.gate.process(frame)
        if sample is not None:
            self._pending.append(sample)

    def discontinuity(self) -> None:
        """The time line of the input broke (replay: a gap longer than its limit, or time going
        back): samples not yet applied are dropped, the filter stops with theta held (it restarts
        on the next wheel speed), the inputs count as never seen, and the output schedule starts
        again at the next tick. Counters and the held theta stay."""
        self._pending = []
        self._settling = self._settling or self._running  # as after an outage
        self._stop_filter()
        self._omega_rad_s = None
        self._newest_sample_s = -math.inf
        self.restart_outputs()
        self.gate.restart()

    # -- tick -------------------------------------------------------------------------------------
    def tick(self, t_s: float, link_healthy: bool = True) -> list[can.Message]:
        """Run the estimator to ``t_s`` and return the frames due at ``t_s``.

        ``link_healthy``: the bus link's health (the daemon's; replay has no link): an estimate
        made while the link is down is DEGRADED.
        """
        self._link_healthy = link_healthy
        pending, self._pending = self._pending, []
        for k in range(1, len(pending)):  # almost always in order already: look first
            if _sample_order(pending[k]) < _sample_order(pending[k - 1]):
                pending.sort(key=_sample_order)
                break
        for sample in pending:
            self._apply(sample)
        gate = self.gate
        est = self.estimator
        if self._running and gate.fresh(_OMEGA, t_s) and gate.fresh(_TORQUE, t_s):
            # Predict to the tick, but never past the newest sample: a frame that arrives after
            # this tick, stamped before it, must still find the filter at or before its time
            # (live, frames arrive late by the receive latency; replay never sees that).
            target = min(t_s, self._newest_sample_s)
            if target > est.t_s:
                try:
                    est.predict(target, self._torque_nm)
                except InvalidInputError as exc:
                    self._estimator_failed(exc)
        out: list[can.Message] = []
        if self.estimates.due(t_s):
            estimate = self._estimate(t_s, gate.validity(t_s).status)
            self.last = estimate
            out.append(road_estimate_frame(self.encoder, estimate))
        if self.status_frames.due(t_s):
            out.append(
                estimator_status_frame(
                    self.encoder, t_s, self.gate, self.last, self.estimates.skipped
                )
            )
        if self.outputs.fd:
            as_fd(out)
        return out

    # -- internals --------------------------------------------------------------------------------
    def _apply(self, sample: InputSample) -> None:
        est = self.estimator
        if sample.t_s > self._newest_sample_s:
            self._newest_sample_s = sample.t_s
        torque = sample.kind is _TORQUE
        if torque:
            silent_s, self._last_torque_s = sample.t_s - self._last_torque_s, sample.t_s
        else:
            silent_s, self._last_omega_s = sample.t_s - self._last_omega_s, sample.t_s
        try:
            outage_s = max(self.gate.timeout_s(sample.kind), self.outputs.outage_s)
            if self._running and silent_s > outage_s:
                self._after_outage(sample.t_s, silent_s)
            if self._running and sample.t_s - est.t_s > self.outputs.max_gap_s:
                self._stop_filter()  # too long a gap: restart on the next wheel speed
            if torque:
                if self._running:
                    est.predict(max(sample.t_s, est.t_s), self._torque_nm)
                self._torque_nm = sample.value
                self._torque_seen = True
                return
            self._omega_rad_s = sample.value
            if not (self._torque_seen and self.gate.fresh(_TORQUE, sample.t_s)):
                return  # no torque, no model: hold
            if self._running:
                est.update(max(sample.t_s, est.t_s), sample.value)
                self._after_update()
                if self._settling and self._converged():
                    # re-converged after an outage: decided on the samples, never on when the
                    # loop looks (a late live tick sees stale inputs; replay would not)
                    self._settling = False
            else:
                self._start_running(sample)
        except InvalidInputError as exc:
            self._estimator_failed(exc)

    def _after_update(self) -> None:
        """Count a wheel speed that failed the estimator's chi-square gate; feed the monitor."""
        diag = self._diagnosed
        if diag is None:
            return
        gated = diag.gated
        if gated:
            self.gate.rejections[RejectReason.INNOVATION] += 1
            self._warn.warning(
                RejectReason.INNOVATION,
                diag.t_s,
                "wheel speed failed the innovation gate (NIS %.1f)",
                diag.nis,
            )
        if self.monitor is not None:
            self.monitor.observe(
                diag.t_s, diag.innovation, diag.innovation_variance, gated, diag.theta
            )

    def _converged(self) -> bool:
        """Theta observable and its standard deviation under ``converged_theta_std``."""
        est = self.estimator
        return est.observable and est.theta_std <= self.outputs.converged_theta_std

    def _stop_filter(self) -> None:
        """Stop the filter, theta held (with its variance, for the restart)."""
        if self._running:
            self._held_theta = self.estimator.theta
            self._restore_snapshot = self.estimator.snapshot()
            self._running = False

    def _after_outage(self, t_s: float, outage_s: float) -> None:
        """An input comes back at ``t_s`` after an outage: the filter's speed, wheel speed and
        bristle states were predicted without it. The estimator holds theta (its reset hold,
        restarted here through its snapshot's ``t_reset_s``, for as long as the outage lasted
        and at most the whole hold; the CUSUM restarts too) while the measurements pull those
        states back, and the core publishes the theta of before, with CONVERGING, until theta
        is observable and its covariance converged again. An estimator without a reset hold
        restarts from the held theta instead."""
        est = self.estimator
        self._held_theta = est.theta
        self._settling = True
        snapshot = dict(est.snapshot())
        hold_s = getattr(est, "reset_hold_s", None)
        if "t_reset_s" in snapshot and isinstance(hold_s, float):
            now_s = max(t_s, est.t_s)
            snapshot["t_reset_s"] = now_s - hold_s + min(outage_s, hold_s)
            try:
                est.restore(snapshot)
                return
            except (InvalidInputError, KeyError, TypeError, ValueError) as exc:
                log.debug("outage: restarting the filter (%s)", exc)
        self._stop_filter()

    def _start_running(self, sample: InputSample) -> None:
        snapshot = self._restore_snapshot
        self.estimator.reset(sample.t_s, sample.value, theta=self._held_theta)
        if snapshot is not None and self._held_theta is not None:
            try:  # keep the saved variance too when the snapshot fits this estimator
                self._restore_theta_variance(snapshot)
            except (InvalidInputError, KeyError, TypeError, ValueError) as exc:
                log.debug("state file: theta only (%s)", exc)
        self._running = True
        self.restarts += 1
        if self.monitor is not None:
            self.monitor.restart()

    def _restore_theta_variance(self, snapshot: dict[str, Any]) -> None:
        restored = dict(self.estimator.snapshot())
        if snapshot.get("kind") != restored.get("kind"):
            return
        for key in restored:
            if key.startswith("theta"):
                restored[key] = snapshot[key]
        self.estimator.restore(restored)

    def _estimator_failed(self, exc: Exception) -> None:
        self.estimator_errors += 1
        self._warn.warning("estimator", self.estimator.t_s, "estimator rejected an input: %s", exc)

    def _estimate(self, t_s: float, input_status: Status) -> Estimate:
        p = self.params
        if self._running:  # the filter's state; held at its last sample while an input is stale
            est = self.estimator
            v, omega, z = est.state
            status = self._status(t_s, input_status)
            held = self._held_theta
            # re-converging after an outage: the theta of before it is published (and the status
            # says CONVERGING) until the restarted filter's own covariance says it has converged
            theta = held if self._settling and held is not None else est.theta
            force = linearise(v, omega, z, 0.0, theta, self._tyre).force_n
            theta_std, innovation = est.theta_std, est.innovation
        else:
            omega = self._omega_rad_s if self._omega_rad_s is not None else 0.0
            v = p.r * omega
            held = self.estimator.theta if self._running else self._held_theta
            theta = self.estimator.theta if held is None else held
            force = 0.0
            # inputs fresh but no wheel-speed sample since they returned: about to restart
            status = input_status if input_status is not Status.OK else Status.CONVERGING
            theta_std = self.estimator.theta_std
            innovation = 0.0
        r_w = p.r * omega
        slip = (r_w - v) / max(abs(v), abs(r_w), SLIP_SPEED_FLOOR_M_S)
        if not all(math.isfinite(q) for q in (theta, v, force, slip)):
            status = Status.FAULT
            theta, v, force, slip = (
                q if math.isfinite(q) else 0.0 for q in (theta, v, force, slip)
            )
        return Estimate(
            t_s, theta, theta_std, p.mu_max(theta), v, omega, force, slip, innovation, status
        )

    def _status(self, t_s: float, input_status: Status) -> Status:
        status = self._filter_status(input_status)
        if status is Status.OK and self.monitor is not None and self.monitor.degraded(t_s):
            return Status.DEGRADED  # the model does not fit the data, or theta on its limit
        return status

    def _filter_status(self, input_status: Status) -> Status:
        est = self.estimator
        if input_status is not Status.OK:
            return input_status
        if not self._link_healthy:
            return Status.DEGRADED
        if self._settling:
            return Status.CONVERGING
        if not est.observable:
            return Status.LOW_EXCITATION
        if est.theta_std > self.outputs.converged_theta_std:
            return Status.CONVERGING
        return Status.OK


def _sample_order(sample: InputSample) -> tuple[float, int]:
    """Time order; at equal times the torque first (it holds from its instant on, zero-order
    hold, so the wheel speed measured at that instant is corrected with it), as the ECU sends
    them, whichever arrived first."""
    return sample.t_s, 0 if sample.kind is _TORQUE else 1
