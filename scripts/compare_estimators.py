"""Theta ISE of estimator kinds on the scenarios, seeds averaged: the table in docs/estimators.md.

    .venv/bin/python scripts/compare_estimators.py --kinds pi_ekf,change_ekf --seeds 0,1,2,3,4

Each run: ``simulate(scenario, seed=s)`` then ``run_estimator`` (reset at sample 0, then
``predict(t_k, u_k-1)`` and ``update(t_k, y_k)``, as the gateway does) with the default config of
the kind at the scenario's R. Prints mean ISE per kind and scenario, the ratio to the first kind,
and the cost per predict+update step.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from roadest_can.estimators.config import EstimatorConfig, make_estimator
from roadest_can.experiments.run import run_estimator
from roadest_can.physics.params import load_vehicle_params
from roadest_can.physics.scenario import load_scenario
from roadest_can.physics.simulator import simulate

SCENARIOS = "paper,paper_traction,ice_patch,paper_100hz,brake_to_standstill"


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--kinds", default="pi_ekf,change_ekf")
    parser.add_argument("--scenarios", default=SCENARIOS)
    parser.add_argument("--seeds", default="0,1,2,3,4")
    args = parser.parse_args()
    params = load_vehicle_params()
    kinds = args.kinds.split(",")
    seeds = [int(s) for s in args.seeds.split(",")]
    print(f"| scenario | {' | '.join(kinds)} |")
    print("|---" * (len(kinds) + 1) + "|")
    cost: dict[str, list[float]] = {k: [] for k in kinds}
    for name in args.scenarios.split(","):
        scenario = load_scenario(name)
        ise: dict[str, list[float]] = {k: [] for k in kinds}
        for seed in seeds:
            sim = simulate(scenario, params, seed=seed)
            for kind in kinds:
                cfg = EstimatorConfig.from_mapping(
                    {"kind": kind, "noise_variance": sim.scenario.noise_variance}
                )
                est = make_estimator(cfg, params)
                t0 = time.perf_counter()
                trace = run_estimator(est, sim)
                cost[kind].append((time.perf_counter() - t0) / (sim.t_s.shape[0] - 1))
                ise[kind].append(trace.score(sim).ise_theta)
        ref = float(np.mean(ise[kinds[0]]))
        cells = [f"{np.mean(ise[k]):.4f} ({np.mean(ise[k]) / ref:.2f})" for k in kinds]
        print(f"| {name} | {' | '.join(cells)} |", flush=True)
    us = [f"{1e6 * float(np.median(cost[k])):.0f}" for k in kinds]
    print(f"| us per predict+update (median, incl. run loop) | {' | '.join(us)} |")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
