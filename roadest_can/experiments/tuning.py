"""Choice of the integral gain K_I by minimising the ISE of theta, eq. (20) of the paper.

The paper minimises ``J = integral (theta - theta_hat)^2 dt`` over K_I for each measurement noise
variance R (Matlab ``fmin``) and plots the optimum against R (its Fig. 6). Here, for one R:

1. the objective is the mean ISE over several seeds with **common random numbers**: the same
   noise sequences for every K_I, so the objective is a smooth function of K_I, not a noisy one;
2. it is searched in ``log10(K_I)``, because the useful gains span decades;
3. a coarse scan over the bounds first brackets the best region (the ISE has a flat plateau for
   tiny gains and diverges for large ones, so Brent's method alone can stop on the plateau), then
   ``scipy.optimize.minimize_scalar(method="bounded")`` refines inside the bracket.

An objective that fails (the estimator diverges and raises, or returns a non-finite ISE) scores
``penalty``, so the search steps back from the unstable region instead of crashing.
"""

from __future__ import annotations

import logging
import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from scipy.optimize import minimize_scalar

from roadest_can.errors import InvalidInputError, RoadestError

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class GainSearch:
    """Where and how finely to search ``log10(K_I)``."""

    log10_min: float = -6.0  #: lower bound of log10(K_I)
    log10_max: float = 0.0  #: upper bound of log10(K_I)
    scan_points: int = 9  #: coarse scan points (>= 3) over the bounds
    xatol: float = 0.01  #: Brent tolerance on log10(K_I) (0.01 = 2.3 %)
    max_evaluations: int = 40  #: Brent's evaluation budget after the scan

    def __post_init__(self) -> None:
        if not (math.isfinite(self.log10_min) and math.isfinite(self.log10_max)):
            raise InvalidInputError("gain search bounds must be finite")
        if self.log10_min >= self.log10_max:
            raise InvalidInputError(
                f"gain search: log10_min {self.log10_min} must be below log10_max {self.log10_max}"
            )
        if self.scan_points < 3:
            raise InvalidInputError(f"gain search: scan_points {self.scan_points} must be >= 3")
        if not self.xatol > 0:
            raise InvalidInputError(f"gain search: xatol {self.xatol} must be > 0")


@dataclass(frozen=True)
class GainOptimum:
    """Result of one search: the best gain found and what it cost."""

    K_I: float
    ise_theta: float  #: objective at K_I
    evaluations: int  #: objective calls (scan + Brent)
    at_bound: bool  #: the optimum is at a search bound: widen the bounds


def minimise_gain(
    objective: Callable[[float], float],
    search: GainSearch = GainSearch(),
    *,
    penalty: float = 1.0e6,
) -> GainOptimum:
    """Minimise ``objective(K_I)`` over ``search`` (module doc: scan, then bounded Brent)."""
    cache: dict[float, float] = {}

    def in_log(log10_k: float) -> float:
        key = round(float(log10_k), 12)
        if key not in cache:
            try:
                value = float(objective(10.0**key))
            except (RoadestError, FloatingPointError, np.linalg.LinAlgError) as exc:
                log.debug("K_I = %.3g failed: %s", 10.0**key, exc)
                value = penalty
            cache[key] = value if math.isfinite(value) else penalty
        return cache[key]

    grid = np.linspace(search.log10_min, search.log10_max, search.scan_points)
    values = [in_log(g) for g in grid]
    best = int(np.argmin(values))
    lo = grid[max(best - 1, 0)]
    hi = grid[min(best + 1, grid.size - 1)]
    result = minimize_scalar(
        in_log,
        bounds=(lo, hi),
        method="bounded",
        options={"xatol": search.xatol, "maxiter": search.max_evaluations},
    )
    candidates = {float(result.x): in_log(float(result.x)), float(grid[best]): values[best]}
    log10_best = min(candidates, key=candidates.__getitem__)
    margin = min(log10_best - search.log10_min, search.log10_max - log10_best)
    at_bound = margin < 2.0 * search.xatol
    return GainOptimum(
        K_I=10.0**log10_best,
        ise_theta=candidates[log10_best],
        evaluations=len(cache),
        at_bound=bool(at_bound),
    )
