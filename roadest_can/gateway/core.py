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
value) and the status says why. When the inputs return within ``OutputConfig.max_gap_s`` the
filter goes on across the gap (predicting with the last torque); after a longer gap it restarts
from the held theta, since its speed and bristle states are no longer worth keeping.
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass
from typing import Any

import can

from roadest_can.errors import InvalidInputError
from roadest_can.estimators.base import Estimator
from roadest_can.frame import Frame
from roadest_can.gateway.config import OutputConfig
from roadest_can.physics import lugre
from roadest_can.physics.params import VehicleParams
from roadest_can.pickling import reduce_dataclass
from roadest_can.protocol.codec import Encoder
from roadest_can.protocol.gate import InputGate, InputSample
from roadest_can.protocol.ratelimit import RateLimitedLog
from roadest_can.protocol.status import Status

log = logging.getLogger(__name__)

#: m/s, floor of the reference speed of the slip ratio (as the plant's)
SLIP_SPEED_FLOOR_M_S = 1e-3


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


class GatewayCore:
    """Input gate + estimator + output scheduling, driven by explicit time."""

    def __init__(
        self,
        gate: InputGate,
        estimator: Estimator,
        params: VehicleParams,
        outputs: OutputConfig,
        encoder: Encoder | None = None,
    ) -> None:
        self.gate = gate
        self.estimator = estimator
        self.params = params
        self.outputs = outputs
        self.encoder = encoder or Encoder()
        self._pending: list[InputSample] = []
        self._running = False  # the estimator has been reset and both inputs are fresh
        self._torque_nm = 0.0
        self._torque_seen = False
        self._omega_rad_s: float | None = None
        self._newest_sample_s = -math.inf  # time of the newest accepted sample
        self._held_theta: float | None = None  # restored from a state file or held on a gap
        self._next_estimate_s: float | None = None
        self._next_status_s: float | None = None
        self.estimator_errors = 0
        self.restarts = 0
        self.overruns = 0  #: loop overruns, reported by the daemon (replay has none)
        self.bus_healthy = True  #: set by the daemon from its bus link
        self.last: Estimate | None = None
        self._restore_snapshot: dict[str, Any] | None = None
        self._warn = RateLimitedLog(log, 5.0)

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

    # -- tick -------------------------------------------------------------------------------------
    def tick(self, t_s: float) -> list[can.Message]:
        """Run the estimator to ``t_s`` and return the frames due at ``t_s``."""
        pending, self._pending = self._pending, []
        for k in range(1, len(pending)):  # almost always in order already: look first
            if _sample_order(pending[k]) < _sample_order(pending[k - 1]):
                pending.sort(key=_sample_order)
                break
        for sample in pending:
            self._apply(sample)
        gate = self.gate
        est = self.estimator
        if self._running and gate.fresh("omega", t_s) and gate.fresh("torque", t_s):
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
        if self._next_estimate_s is None:
            self._next_estimate_s = t_s
            self._next_status_s = t_s
        if t_s >= self._next_estimate_s:
            self._next_estimate_s = _next_due(
                self._next_estimate_s, self.outputs.road_estimate_period_s, t_s
            )
            estimate = self._estimate(t_s, gate.validity(t_s).status)
            self.last = estimate
            out.append(self.encoder.road_estimate(
                t_s, estimate.theta, estimate.mu_max, estimate.v_est_m_s,
                estimate.friction_force_n, estimate.slip, estimate.status,
            ))  # fmt: skip
        assert self._next_status_s is not None
        if t_s >= self._next_status_s:
            self._next_status_s = _next_due(
                self._next_status_s, self.outputs.estimator_status_period_s, t_s
            )
            groups = self.gate.rejections_by_group()
            last = self.last
            out.append(self.encoder.estimator_status(
                t_s,
                last.theta_std if last is not None else 0.0,
                last.innovation if last is not None else 0.0,
                groups["format"], groups["e2e"], groups["value"], self.overruns,
            ))  # fmt: skip
        if self.outputs.fd:
            for msg in out:
                msg.is_fd = True
                msg.bitrate_switch = True
        return out

    # -- internals --------------------------------------------------------------------------------
    def _apply(self, sample: InputSample) -> None:
        est = self.estimator
        if sample.t_s > self._newest_sample_s:
            self._newest_sample_s = sample.t_s
        try:
            if self._running and sample.t_s - est.t_s > self.outputs.max_gap_s:
                self._held_theta = est.theta
                self._restore_snapshot = est.snapshot()
                self._running = False  # too long a gap: restart on the next wheel speed
            if sample.kind == "torque":
                if self._running:
                    est.predict(max(sample.t_s, est.t_s), self._torque_nm)
                self._torque_nm = sample.value
                self._torque_seen = True
                return
            self._omega_rad_s = sample.value
            if not (self._torque_seen and self.gate.fresh("torque", sample.t_s)):
                return  # no torque, no model: hold
            if self._running:
                est.update(max(sample.t_s, est.t_s), sample.value)
            else:
                self._start_running(sample)
        except InvalidInputError as exc:
            self._estimator_failed(exc)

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
            theta = est.theta
            force = lugre.tyre_force(v, omega, z, theta, p)
            status = self._status(input_status)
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

    def _status(self, input_status: Status) -> Status:
        est = self.estimator
        if input_status is not Status.OK:
            return input_status
        if not self.bus_healthy:
            return Status.DEGRADED
        if not est.observable:
            return Status.LOW_EXCITATION
        if est.theta_std > self.outputs.converged_theta_std:
            return Status.CONVERGING
        return Status.OK


def _sample_order(sample: InputSample) -> tuple[float, int]:
    """Time order; at equal times the torque first (it holds from its instant on, zero-order
    hold, so the wheel speed measured at that instant is corrected with it), as the ECU sends
    them, whichever arrived first."""
    return sample.t_s, 0 if sample.kind == "torque" else 1


def _next_due(due_s: float, period_s: float, now_s: float) -> float:
    """The next deadline after ``now_s`` on the grid ``due_s + k*period_s``."""
    due_s += period_s
    if due_s <= now_s:
        due_s += (math.floor((now_s - due_s) / period_s) + 1) * period_s
    return due_s
