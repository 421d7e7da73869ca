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
