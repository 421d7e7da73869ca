"""The K_I-versus-R curve (the paper's Fig. 6): one gain search per R, in a worker pool.

For each R the plant is simulated once per seed with measurement noise of variance R (the noise
of seed ``s`` is the same for every K_I: common random numbers), and
:func:`roadest_can.experiments.tuning.minimise_gain` minimises the mean ISE of theta over the
seeds. The estimator is built from ``base`` with ``noise_variance = R`` and the trial ``K_I``, so
its own R matches the noise (the paper tunes K_I for a known noise level).
"""

from __future__ import annotations

import dataclasses
import logging
import math
from collections.abc import Sequence
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass

import numpy as np

from roadest_can.errors import InvalidInputError
from roadest_can.estimators.config import EstimatorConfig, make_estimator
from roadest_can.estimators.ki_table import KiPoint, KiTable
from roadest_can.estimators.pi_ekf import PAPER_SAMPLE_S
from roadest_can.experiments.metrics import integral_square_error
from roadest_can.experiments.run import run_estimator
from roadest_can.experiments.tuning import GainOptimum, GainSearch, minimise_gain
from roadest_can.physics.params import VehicleParams
from roadest_can.physics.scenario import Scenario
from roadest_can.physics.simulator import SimResult, simulate

log = logging.getLogger(__name__)

#: what K_I means: eq. (19) per the paper's 1 ms sample, scaled with dt by the estimator
K_I_UNIT = f"theta per rad/s per {PAPER_SAMPLE_S * 1e3:g} ms sample"


def noise_grid(r_min: float = 1e-3, r_max: float = 1.0, points: int = 13) -> tuple[float, ...]:
    """``points`` values of R spaced evenly in log between ``r_min`` and ``r_max``."""
    if not (0 < r_min < r_max) or points < 2:
        raise InvalidInputError("noise grid: need 0 < r_min < r_max and points >= 2")
    return tuple(float(r) for r in np.logspace(math.log10(r_min), math.log10(r_max), points))


@dataclass(frozen=True)
class TuneJob:
    """One gain search: everything a worker process needs (picklable)."""

    scenario: Scenario
    params: VehicleParams
    noise_variance: float  #: R of the simulated noise and of the estimator
    seeds: tuple[int, ...]
    base: EstimatorConfig  #: the estimator; ``noise_variance`` and ``K_I`` are set per trial
    search: GainSearch


def mean_ise(job: TuneJob, sims: Sequence[SimResult], k_i: float) -> float:
    """Mean ISE of theta over ``sims`` with gain ``k_i``."""
    config = dataclasses.replace(job.base, noise_variance=job.noise_variance).with_pi_ekf(K_I=k_i)
    total = 0.0
    for sim in sims:
        trace = run_estimator(make_estimator(config, job.params), sim)
        total += integral_square_error(sim.t_s, sim.theta, trace.theta_hat)
    return total / len(sims)


def run_job(job: TuneJob) -> GainOptimum:
    """Simulate the seeds once, then search K_I (the worker's entry point)."""
    sims = [
        simulate(job.scenario, job.params, noise_variance=job.noise_variance, seed=seed)
        for seed in job.seeds
    ]
    found = minimise_gain(lambda k: mean_ise(job, sims, k), job.search)
    log.info(
        "R = %.4g: K_I = %.4g, mean ISE = %.4g (%d evaluations%s)",
        job.noise_variance,
        found.K_I,
        found.ise_theta,
        found.evaluations,
        ", AT THE SEARCH BOUND" if found.at_bound else "",
    )
    return found


def tune_table(
    scenario: Scenario,
    params: VehicleParams,
    noise_variances: Sequence[float],
    seeds: Sequence[int],
    *,
    base: EstimatorConfig,
    search: GainSearch | None = None,
    workers: int = 2,
    command: str = "",
) -> tuple[KiTable, list[GainOptimum]]:
    """Tune K_I for each R (ascending); returns the table and the raw search results."""
    if not seeds:
        raise InvalidInputError("tune: need at least one seed")
    rs = sorted(float(r) for r in noise_variances)
    search = search or GainSearch()
    jobs = [TuneJob(scenario, params, r, tuple(seeds), base, search) for r in rs]
    if workers > 1 and len(jobs) > 1:
        with ProcessPoolExecutor(max_workers=min(workers, len(jobs))) as pool:
            found = list(pool.map(run_job, jobs))
    else:
        found = [run_job(job) for job in jobs]
    table = KiTable(
        estimator=base.kind.value,
        scenario=scenario.name,
        rate_hz=scenario.rate_hz,
        seeds=tuple(int(s) for s in seeds),
        command=command,
        k_i_unit=K_I_UNIT,
        points=tuple(KiPoint(r, f.K_I, f.ise_theta) for r, f in zip(rs, found, strict=True)),
    )
    return table, found
