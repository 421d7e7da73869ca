"""The paper's experiments (Fig. 4-9) and the wider comparison, as one list of runs.

A :class:`RunSpec` is one estimator on one scenario at one plant noise variance R; it is run for
each seed (the seed selects the noise draw, the truth is the same) and its metrics are averaged
into a :class:`RunRecord`. Runs go through a process pool; the traces of the first seed of the
runs a figure needs come back with the metrics.

The experiments (``plan``):

* Fig. 4: ``paper`` without noise, passivity observer and PI-EKF. An EKF needs R > 0: the filter
  is given the smallest tuned R (0.001) and the K_I tuned for it.
* Fig. 5: ``paper`` at R = 0.1, the same two estimators, K_I tuned for 0.1.
* Fig. 6: the K_I table (``configs/ki_table.yaml`` or re-tuned).
* Fig. 7-9: PI-EKF at R = 0.1 with the K_I tuned for R = 0.1, 1 and 0.01 (the filter's own R is
  the true 0.1; only the gain is mistuned, as in the paper).
* Every estimator kind (PI-EKF sign-correct and paper-literal, passivity, augmented EKF, the
  beyond-paper estimators of ``BEYOND``) on every comparison scenario at R = 0.1.
"""

from __future__ import annotations

import dataclasses
import logging
import math
from collections.abc import Mapping, Sequence
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass, field
from functools import lru_cache
from typing import Any

import numpy as np

from roadest_can.estimators.config import (
    EstimatorConfig,
    PiEkfGains,
    Sensitivity,
    make_estimator,
)
from roadest_can.estimators.ki_table import KiTable
from roadest_can.estimators.kinds import EstimatorKind
from roadest_can.experiments.metrics import RunMetrics
from roadest_can.experiments.run import EstimateTrace, run_estimator
from roadest_can.physics.params import VehicleParams, load_vehicle_params
from roadest_can.physics.scenario import load_scenario
from roadest_can.physics.simulator import SimResult, simulate

log = logging.getLogger(__name__)

PAPER_R = 0.1  #: (rad/s)^2, the noise of the paper's Fig. 5 and 7-9
MISTUNED_FOR = (1.0, 0.01)  #: Fig. 8 and 9: K_I tuned for ten times more / less noise
#: beyond-paper estimators compared at R = 0.1: record label -> EstimatorConfig mapping.
#: ``adaptive_ekf`` is the factory's defaults. ``adaptive_ekf_tuned`` changes one number, the
#: prior variance of theta: 0.003 (theta0 = 1 +- 0.055) instead of 0.25 (+- 0.5), with which theta
#: wanders while it is still unobservable at the start. Chosen on noise seeds 100-102 (not the
#: records' seeds) over q_theta in {0.003, 0.005, 0.01} x p_theta0 in {0.003, 0.01, 0.03} as the
#: one with the smallest worst-case ISE ratio to the PI-EKF over the paper, traction, ice-patch,
#: 100 Hz and standstill scenarios (the adaptive inflation of q_theta covers the jumps), with the
#: estimators of commit 8d086aa (before the brake-lock handling). ``change_ekf`` is the estimators'
#: beyond-paper filter with its defaults (tuned by its author on seeds 0-4).
BEYOND: dict[str, dict[str, Any]] = {
    "adaptive_ekf": {"kind": "adaptive_ekf"},
    "adaptive_ekf_tuned": {
        "kind": "adaptive_ekf",
        "adaptive_ekf": {"p_theta0": 0.003, "q_theta": 0.003},
    },
    "change_ekf": {"kind": "change_ekf"},
}
#: first noise seed of the records: disjoint from every seed used for tuning (0-4, 100-102)
FIRST_SEED = 1000
COMPARISON_SCENARIOS = (
    "paper",
    "paper_100hz",
    "paper_traction",
    "ice_patch",
    "brake_to_standstill",
    "coast",
)


@dataclass(frozen=True)
class RunSpec:
    """One estimator on one scenario at one plant noise variance."""

    label: str  #: estimator name in the records ("pi_ekf", "pi_ekf_paper", ...)
    config: EstimatorConfig  #: its config (``noise_variance`` is the filter's R)
    scenario: str  #: scenario name (configs/scenarios/)
    noise_variance: float  #: R of the simulated measurement noise (0: noiseless)
    k_i_tuned_for: float | None = None  #: R the K_I was tuned for (PI-EKF only)

    @property
    def K_I(self) -> float | None:
        return self.config.resolved_k_i() if self.config.kind is EstimatorKind.PI_EKF else None


@dataclass(frozen=True)
class RunRecord:
    """Metrics of one :class:`RunSpec`, averaged over its seeds (one row of results.md)."""

    estimator: str
    scenario: str
    R: float  #: plant noise variance
    K_I: float | None
    ise_theta: float  #: mean over seeds
    rmse_v: float  #: mean over seeds
    rmse_z: float  #: mean over seeds
    final_theta_error: float  #: mean over seeds
    settling_time_s: float | None  #: median over the seeds that settled (None: none did)
    seeds: int  #: seeds averaged
    settled: int  #: seeds that settled (metrics.settling_time_s)
    theta_noise_std: float  #: mean over seeds of the tail spread of the theta error
    ise_theta_std: float  #: standard deviation of the ISE over seeds
    k_i_tuned_for: float | None  #: R the K_I was tuned for
    filter_R: float  #: the estimator's own R

    def as_dict(self) -> dict[str, object]:
        return dataclasses.asdict(self)


@dataclass
class RunOutput:
    """What a worker returns for one (spec, seed)."""

    index: int
    seed: int
    metrics: RunMetrics
    trace: EstimateTrace | None = None
    sim: SimResult | None = None


@dataclass(frozen=True)
class Plan:
    specs: tuple[RunSpec, ...]
    seeds: tuple[int, ...]
    figure_seed: int = field(init=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "figure_seed", self.seeds[0])


def mistuned_label(tuned_for: float) -> str:
    """Record name of the PI-EKF at R = 0.1 with the K_I tuned for ``tuned_for``."""
    return f"pi_ekf[K_I for R={tuned_for:g}]"


def _pi_config(
    table: KiTable, filter_r: float, tuned_for: float, sensitivity: Sensitivity = Sensitivity.SIGNED
) -> EstimatorConfig:
    gains = PiEkfGains(K_I=table.k_i_for(tuned_for), sensitivity=sensitivity)
    return EstimatorConfig(kind=EstimatorKind.PI_EKF, noise_variance=filter_r, pi_ekf=gains)


def plan(
    table: KiTable,
    seeds: Sequence[int],
    scenarios: Sequence[str] = COMPARISON_SCENARIOS,
    beyond: Mapping[str, Mapping[str, Any]] | None = None,
) -> Plan:
    """The list of runs (module doc); ``table`` gives K_I for each R."""
    low_r = table.points[0].R
    specs: list[RunSpec] = [
        RunSpec("passivity", EstimatorConfig(EstimatorKind.PASSIVITY, low_r), "paper", 0.0),
        RunSpec("pi_ekf", _pi_config(table, low_r, low_r), "paper", 0.0, low_r),
    ]
    for wrong_r in MISTUNED_FOR:
        config = _pi_config(table, PAPER_R, wrong_r)
        specs.append(RunSpec(mistuned_label(wrong_r), config, "paper", PAPER_R, wrong_r))
    kinds: list[tuple[str, EstimatorConfig, float | None]] = [
        ("pi_ekf", _pi_config(table, PAPER_R, PAPER_R), PAPER_R),
        ("pi_ekf_paper", _pi_config(table, PAPER_R, PAPER_R, Sensitivity.PAPER), PAPER_R),
        ("passivity", EstimatorConfig(EstimatorKind.PASSIVITY, PAPER_R), None),
        ("augmented_ekf", EstimatorConfig(EstimatorKind.AUGMENTED_EKF, PAPER_R), None),
    ]
    for label, overrides in (BEYOND if beyond is None else beyond).items():
        config = EstimatorConfig.from_mapping({**overrides, "noise_variance": PAPER_R}, label)
        kinds.append((label, config, None))
    for scenario in scenarios:
        for label, config, tuned_for in kinds:
            specs.append(RunSpec(label, config, scenario, PAPER_R, tuned_for))
    return Plan(tuple(specs), tuple(int(s) for s in seeds))


@lru_cache(maxsize=16)
def _simulation(scenario: str, noise_variance: float, seed: int) -> SimResult:
    """Cached per worker process: the estimators of one scenario share the run."""
    return simulate(load_scenario(scenario), _params(), noise_variance=noise_variance, seed=seed)


@lru_cache(maxsize=1)
def _params() -> VehicleParams:
    return load_vehicle_params()


def _run_one(job: tuple[int, RunSpec, int, bool]) -> RunOutput:
    index, spec, seed, keep = job
    sim = _simulation(spec.scenario, spec.noise_variance, seed)
    trace = run_estimator(make_estimator(spec.config, _params()), sim)
    metrics = trace.score(sim)
    return RunOutput(index, seed, metrics, trace if keep else None, sim if keep else None)


def execute(
    the_plan: Plan, *, workers: int = 2
) -> tuple[list[RunRecord], dict[int, tuple[SimResult, EstimateTrace]]]:
    """Run every spec for every seed; returns the records and the first seed's traces by spec.

    A noiseless spec is run once (every seed would give the same run).
    """
    jobs: list[tuple[int, RunSpec, int, bool]] = []
    for i, spec in enumerate(the_plan.specs):
        seeds = the_plan.seeds[:1] if spec.noise_variance == 0.0 else the_plan.seeds
        for seed in seeds:
            jobs.append((i, spec, seed, seed == the_plan.figure_seed))
    # group by scenario, noise and seed so each worker's simulation cache is reused
    jobs.sort(key=lambda j: (j[1].scenario, j[1].noise_variance, j[2], j[0]))
    if workers > 1:
        with ProcessPoolExecutor(max_workers=workers) as pool:
            outputs = list(pool.map(_run_one, jobs, chunksize=max(1, len(jobs) // (4 * workers))))
    else:
        outputs = [_run_one(job) for job in jobs]
    by_spec: dict[int, list[RunOutput]] = {}
    traces: dict[int, tuple[SimResult, EstimateTrace]] = {}
    for out in outputs:
        by_spec.setdefault(out.index, []).append(out)
        if out.trace is not None and out.sim is not None:
            traces[out.index] = (out.sim, out.trace)
    records = [_record(spec, by_spec[i]) for i, spec in enumerate(the_plan.specs)]
    return records, traces


def _record(spec: RunSpec, outputs: Sequence[RunOutput]) -> RunRecord:
    ms = [o.metrics for o in outputs]
    ise = np.array([m.ise_theta for m in ms])
    settled = [m.settling_time_s for m in ms if m.settling_time_s is not None]
    return RunRecord(
        estimator=spec.label,
        scenario=spec.scenario,
        R=spec.noise_variance,
        K_I=spec.K_I,
        ise_theta=float(ise.mean()),
        rmse_v=float(np.mean([m.rmse_v for m in ms])),
        rmse_z=float(np.mean([m.rmse_z for m in ms])),
        final_theta_error=float(np.mean([m.final_theta_error for m in ms])),
        settling_time_s=float(np.median(settled)) if settled else None,
        seeds=len(ms),
        settled=len(settled),
        theta_noise_std=float(np.mean([m.theta_noise_std for m in ms])),
        ise_theta_std=float(ise.std(ddof=1)) if len(ms) > 1 else 0.0,
        k_i_tuned_for=spec.k_i_tuned_for,
        filter_R=spec.config.noise_variance,
    )


def finite_or_none(value: float | None) -> float | None:
    """JSON has no NaN/inf: a diverged run's metric is written as null."""
    return value if value is not None and math.isfinite(value) else None
