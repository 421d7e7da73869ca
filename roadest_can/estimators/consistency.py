"""Does the model fit the data? A consistency monitor on the one-wheel EKFs' innovations.

The gateway core (:mod:`roadest_can.gateway.core`) feeds it every wheel-speed update of the
estimator (time, innovation ``e``, its variance ``S``, whether the chi-square gate rejected it,
theta) and asks :meth:`ConsistencyMonitor.degraded` when it decides the status. Three checks, each
of which turns the status to DEGRADED, and keeps it there for ``hold_s`` after it last failed:

* **Innovation power** (time-averaged NIS, Bar-Shalom et al. 2001, 5.4.2): the exponentially
  weighted mean of ``NIS = e^2/S`` over ``window_s`` is 1 for a consistent filter; above
  ``nis_limit`` the innovations are larger than the filter believes (a frozen or wrong sensor, a
  model that has lost the data). Gated samples enter with ``NIS`` capped at the gate's threshold,
  so that one spike (rejected by the gate) does not raise it alone.
* **Innovation bias**: the weighted mean ``m`` of ``nu = e/sqrt(S)`` over the same window, with
  weights ``a_k = 1 - exp(-dt_k/window_s)``. For white, unit-variance ``nu`` its variance is
  ``V = sum_k w_k^2`` (``V <- (1-a)^2 V + a^2``), so ``T = m^2/V`` is chi-square(1); above
  ``bias_limit`` the filter's prediction is off in one direction for longer than noise explains.
  That is what a wrong torque, inertia or load does while theta is still moving to absorb it
  (``change_ekf`` re-estimates R, so the power test alone does not see it: the R estimate grows
  with the misfit and the NIS stays near 1).
* **Range limit**: theta rests on a bound of the physical range (within ``limit_margin`` of it,
  relative): the data ask for a theta that the vehicle profile says no road has.

Nothing here reads the clock or changes the estimator.
"""

from __future__ import annotations

import enum
import math


class Inconsistency(enum.Enum):
    """Why the monitor says the model does not fit the data."""

    NIS = "nis"  #: time-averaged NIS above its limit
    BIAS = "bias"  #: innovation mean off zero beyond its chi-square limit
    RANGE = "theta_range"  #: theta on a bound of its physical range


#: the checks in the order of the monitor's per-check lists
CHECKS = (Inconsistency.NIS, Inconsistency.BIAS, Inconsistency.RANGE)


class ConsistencyMonitor:
    """Windowed innovation statistics and theta's range (module doc)."""

    def __init__(
        self,
        theta_bounds: tuple[float, float],
        *,
        window_s: float,
        nis_limit: float,
        bias_limit: float,
        hold_s: float,
        limit_margin: float,
        gate_nis: float,
    ) -> None:
        self.theta_bounds = theta_bounds
        self.window_s = window_s  #: s, exponential window of both statistics
        self.nis_limit = nis_limit  #: time-averaged NIS above which the status is DEGRADED
        self.bias_limit = bias_limit  #: chi-square(1) level of the innovation-mean test
        self.hold_s = hold_s  #: s DEGRADED after a check last failed
        self.limit_margin = limit_margin  #: relative distance to a bound that counts as on it
        self.gate_nis = gate_nis  #: NIS cap of a gated sample in the average
        self.failures: dict[Inconsistency, int] = {c: 0 for c in Inconsistency}  #: onsets
        self.peak_nis = 0.0  #: largest NIS of one update seen (gated or not), since construction
        self.peak_bias = 0.0  #: largest innovation-mean statistic T seen, since construction
        # per check (NIS, BIAS, RANGE): time it last failed (kept over a restart: the filter
        # restarts from the theta that the check doubted), failing at the last update
        self._failed_at_s = [-math.inf, -math.inf, -math.inf]
        self.restart()

    def restart(self) -> None:
        """Forget the statistics (a filter restart); counters, peaks and holds stay."""
        self.mean_nis = 1.0  #: time-averaged NIS
        self.mean_nu = 0.0  #: weighted mean of the normalised innovation
        self._weight2 = 0.0  # sum of squared weights: the variance of mean_nu under H0
        self._t_s = math.nan  # time of the last update (NaN: none yet)
        self._failing = [False, False, False]

    @property
    def bias_statistic(self) -> float:
        """``T = m^2 / V``, chi-square(1) while the innovations are white and unbiased."""
        if self._weight2 <= 0.0:
            return 0.0
        return self.mean_nu * self.mean_nu / self._weight2

    def observe(
        self, t_s: float, innovation: float, variance: float, gated: bool, theta: float
    ) -> None:
        """One wheel-speed update of the estimator at ``t_s`` (the estimator's numbers are
        finite: it refuses anything else)."""
        if not variance > 0.0:
            return
        dt = t_s - self._t_s
        self._t_s = t_s
        if dt > 0.0:  # False for the first update (NaN)
            a = 1.0 - math.exp(-dt / self.window_s)
            nis = innovation * innovation / variance
            if nis > self.peak_nis:
                self.peak_nis = nis
            if gated and nis > self.gate_nis:
                nis = self.gate_nis
            nu = innovation / math.sqrt(variance)
            self.mean_nis += a * (nis - self.mean_nis)
            self.mean_nu += a * (nu - self.mean_nu)
            self._weight2 = (1.0 - a) * (1.0 - a) * self._weight2 + a * a
        bias = self.bias_statistic
        if bias > self.peak_bias:
            self.peak_bias = bias
        lo, hi = self.theta_bounds
        margin = self.limit_margin
        self._check(0, self.mean_nis > self.nis_limit, t_s)
        self._check(1, bias > self.bias_limit, t_s)
        self._check(2, theta <= lo * (1.0 + margin) or theta >= hi * (1.0 - margin), t_s)

    def _check(self, index: int, fails: bool, t_s: float) -> None:
        if not fails:
            self._failing[index] = False
            return
        if not self._failing[index]:
            self._failing[index] = True
            if t_s - self._failed_at_s[index] > self.hold_s:  # a new onset, not a flicker
                self.failures[CHECKS[index]] += 1
        self._failed_at_s[index] = t_s

    def degraded(self, t_s: float) -> list[Inconsistency]:
        """The checks that failed within ``hold_s`` before ``t_s`` (empty: consistent)."""
        failed = zip(CHECKS, self._failed_at_s, strict=True)
        return [c for c, at in failed if t_s - at <= self.hold_s]
