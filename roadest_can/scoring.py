"""Scoring the gateway's RoadEstimate frames against the virtual ECU's SimTruth frames.

Used by the demo, the HIL tests and anyone holding a recording with both. Each estimate at time
``t`` is compared with the latest truth at or before ``t``; the ISE is the sum of the squared
errors times the time each estimate stood (the interval to the next estimate).
"""

from __future__ import annotations

import bisect
from dataclasses import dataclass, field


@dataclass(frozen=True)
class Score:
    estimates: int
    ise_theta: float  #: s, integral of (theta_hat - theta)^2
    rms_theta_error: float
    final_theta_error: float
    duration_s: float


@dataclass
class ThetaScorer:
    """Collects (t, theta) truth and estimate samples; order of arrival does not matter."""

    truth_t: list[float] = field(default_factory=list)
    truth_theta: list[float] = field(default_factory=list)
    est_t: list[float] = field(default_factory=list)
    est_theta: list[float] = field(default_factory=list)

    def add_truth(self, t_s: float, theta: float) -> None:
        self.truth_t.append(t_s)
        self.truth_theta.append(theta)

    def add_estimate(self, t_s: float, theta: float) -> None:
        self.est_t.append(t_s)
        self.est_theta.append(theta)

    def score(self, from_s: float | None = None, until_s: float | None = None) -> Score:
        """ISE over estimates in ``[from_s, until_s]`` that have a truth before them."""
        truth = sorted(zip(self.truth_t, self.truth_theta, strict=True))
        est = sorted(zip(self.est_t, self.est_theta, strict=True))
        if not truth or not est:
            return Score(0, float("nan"), float("nan"), float("nan"), 0.0)
        truth_times = [t for t, _ in truth]
        pairs = []
        for t, theta_hat in est:
            if (from_s is not None and t < from_s) or (until_s is not None and t > until_s):
                continue
            i = bisect.bisect_right(truth_times, t) - 1
            if i >= 0:
                pairs.append((t, theta_hat - truth[i][1]))
        if len(pairs) < 2:
            return Score(len(pairs), float("nan"), float("nan"), float("nan"), 0.0)
        ise = sum(err * err * (pairs[k + 1][0] - t) for k, (t, err) in enumerate(pairs[:-1]))
        duration = pairs[-1][0] - pairs[0][0]
        rms = (ise / duration) ** 0.5 if duration > 0 else float("nan")
        return Score(len(pairs), ise, rms, abs(pairs[-1][1]), duration)


# ---- the car figures (issue 16): road class, false alarms, missed low friction, delay, v_est

#: s, an estimate stands until the next one, but never longer than this (a silent gateway is not
#: scored as if its last estimate held)
MAX_HOLD_S = 0.5
#: s, a true road class that holds for less than this is a transition, not a change of its own
MIN_CLASS_S = 2.0


@dataclass(frozen=True)
class CarTruth:
    """The simulator's truth at one instant (``SimTruthCar`` and ``SimTruthTyre``)."""

    road_class: int  #: RoadClass value under the front axle
    v_m_s: float
    excited: bool


@dataclass(frozen=True)
class CarEstimate:
    """One RoadEstimate: its status, road class (``road_class`` signal, else from mu_max)."""

    ok: bool
    road_class: int
    v_m_s: float


@dataclass(frozen=True)
class CarScore:
    """The figures of a car run (time in seconds, weighted by how long each estimate stood)."""

    scored_s: float  #: time covered by estimates with a truth before them
    ok_s: float  #: of which with status OK
    class_accuracy_ok: float  #: fraction of ``ok_s`` with the true class (NaN if no OK time)
    within_one_class_ok: float  #: fraction of ``ok_s`` at most one class off
    false_low_friction_s: float  #: dry road, status OK, a lower-friction class claimed
    low_friction_excited_s: float  #: time on a low-friction road (not DRY) while excited
    missed_low_friction_s: float  #: of that, time without an OK low-friction claim
    #: per change of the true class (classes held for less than MIN_CLASS_S are transitions, not
    #: changes); None: never found
    change_delays_s: tuple[float | None, ...]
    v_est_rel_rms: float  #: RMS of (v_est - v)/v while v > 1 m/s

    @property
    def worst_delay_s(self) -> float | None:
        if not self.change_delays_s or any(d is None for d in self.change_delays_s):
            return None
        return max(d for d in self.change_delays_s if d is not None)


@dataclass
class CarScorer:
    """Collects (t, truth) and (t, estimate) samples; order of arrival does not matter."""

    dry_class: int = 0  #: RoadClass.DRY.value
    min_class_s: float = MIN_CLASS_S  #: s, shorter true classes are transitions (``_delays``)
    truth: list[tuple[float, CarTruth]] = field(default_factory=list)
    estimates: list[tuple[float, CarEstimate]] = field(default_factory=list)

    def add_truth(self, t_s: float, truth: CarTruth) -> None:
        self.truth.append((t_s, truth))

    def add_estimate(self, t_s: float, estimate: CarEstimate) -> None:
        self.estimates.append((t_s, estimate))

    def score(self, from_s: float | None = None, until_s: float | None = None) -> CarScore:
        truth = sorted(self.truth, key=lambda p: p[0])
        est = sorted(
            (
                p
                for p in self.estimates
                if (from_s is None or p[0] >= from_s) and (until_s is None or p[0] <= until_s)
            ),
            key=lambda p: p[0],
        )
        times = [t for t, _ in truth]
        scored = ok_s = right = within = false_low = low_exc = missed = 0.0
        v_err2 = v_time = 0.0
        for k, (t, e) in enumerate(est):
            i = bisect.bisect_right(times, t) - 1
            if i < 0 or k + 1 >= len(est):
                continue
            w = min(est[k + 1][0] - t, MAX_HOLD_S)
            tr = truth[i][1]
            scored += w
            if e.ok:
                ok_s += w
                right += w * (e.road_class == tr.road_class)
                within += w * (abs(e.road_class - tr.road_class) <= 1)
                if tr.road_class == self.dry_class and e.road_class != self.dry_class:
                    false_low += w
            if tr.road_class != self.dry_class and tr.excited:
                low_exc += w
                if not (e.ok and e.road_class != self.dry_class):
                    missed += w
            if tr.v_m_s > 1.0:
                v_err2 += w * ((e.v_m_s - tr.v_m_s) / tr.v_m_s) ** 2
                v_time += w
        return CarScore(
            scored_s=scored,
            ok_s=ok_s,
            class_accuracy_ok=right / ok_s if ok_s > 0 else float("nan"),
            within_one_class_ok=within / ok_s if ok_s > 0 else float("nan"),
            false_low_friction_s=false_low,
            low_friction_excited_s=low_exc,
            missed_low_friction_s=missed,
            change_delays_s=self._delays(truth, est),
            v_est_rel_rms=(v_err2 / v_time) ** 0.5 if v_time > 0 else float("nan"),
        )

    def _delays(
        self, truth: list[tuple[float, CarTruth]], est: list[tuple[float, CarEstimate]]
    ) -> tuple[float | None, ...]:
        """Per change of the true class: time until an OK estimate first gives the new class
        (before the class changes again; None if it never does). A class that holds for less
        than ``min_class_s`` is a transition (a smooth change from dry to snow passes through
        wet): not a change of its own; the change is to the class that follows it."""
        if not truth or not est:
            return ()
        # segments of one true class: (start s, end s, class)
        segments: list[tuple[float, float, int]] = []
        for t, tr in truth:
            if segments and segments[-1][2] == tr.road_class:
                segments[-1] = (segments[-1][0], t, tr.road_class)
            else:
                if segments:
                    segments[-1] = (segments[-1][0], t, segments[-1][2])
                segments.append((t, t, tr.road_class))
        kept = segments[:1] + [g for g in segments[1:] if g[1] - g[0] >= self.min_class_s]
        changes = [
            (kept[k][0], kept[k][2]) for k in range(1, len(kept)) if kept[k][2] != kept[k - 1][2]
        ]
        est_times = [t for t, _ in est]
        delays: list[float | None] = []
        for n, (t_change, cls) in enumerate(changes):
            end = changes[n + 1][0] if n + 1 < len(changes) else est[-1][0]
            found = None
            for t, e in est[bisect.bisect_left(est_times, t_change) :]:
                if t > end:
                    break
                if e.ok and e.road_class == cls:
                    found = t - t_change
                    break
            delays.append(found)
        return tuple(delays)
