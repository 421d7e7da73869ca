"""``roadest-can paper --out DIR``: the paper's Fig. 4-9 and the estimator comparison.

    roadest-can paper --out docs/results [--seeds 10] [--quick] [--retune] [--workers 2]

Writes PNG figures, ``results.json`` and ``results.md`` (one record per run, the paper's claims
checked against the measurements). ``--quick`` uses one seed (under a minute); ``--retune``
re-tunes the K_I table first (written to DIR/ki_table.yaml) instead of reading
``configs/ki_table.yaml``.
"""

from __future__ import annotations

import argparse
import logging
import time
from pathlib import Path

from roadest_can.argtypes import positive_int, seed
from roadest_can.errors import ConfigError
from roadest_can.estimators.config import EstimatorConfig, PiEkfGains
from roadest_can.estimators.ki_table import load_ki_table, write_ki_table
from roadest_can.estimators.kinds import EstimatorKind
from roadest_can.experiments.paper import (
    BEYOND,
    COMPARISON_SCENARIOS,
    FIRST_SEED,
    execute,
    plan,
)
from roadest_can.experiments.report import (
    check_claims,
    write_figures,
    write_json,
    write_markdown,
)
from roadest_can.experiments.tune_ki import noise_grid, tune_table
from roadest_can.physics.params import load_vehicle_params
from roadest_can.physics.scenario import load_scenario
from roadest_can.resources import config_path

log = logging.getLogger(__name__)


def add_subparser(subparsers: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    parser = subparsers.add_parser(
        "paper",
        help="run the paper's experiments (Fig. 4-9) and the estimator comparison",
        description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("--out", type=Path, required=True, help="output directory")
    parser.add_argument("--seeds", type=positive_int, default=10, help="noise seeds per noisy run")
    parser.add_argument(
        "--first-seed",
        type=seed,
        default=FIRST_SEED,
        help=f"seeds are first-seed, +1, ... (default {FIRST_SEED}: none used for tuning)",
    )
    parser.add_argument("--quick", action="store_true", help="one seed, no re-tuning (< 60 s)")
    parser.add_argument("--retune", action="store_true", help="re-tune K_I first (minutes)")
    parser.add_argument("--workers", type=positive_int, default=2, help="worker processes")
    parser.add_argument(
        "--ki-table", type=Path, default=None, help="K_I table (default configs/ki_table.yaml)"
    )
    parser.set_defaults(func=run)


def _command_line(args: argparse.Namespace) -> str:
    words = ["roadest-can", "paper", "--out", str(args.out)]
    if args.quick:
        words.append("--quick")
    else:
        words += ["--seeds", str(args.seeds)]
    if args.first_seed != FIRST_SEED:
        words += ["--first-seed", str(args.first_seed)]
    if args.retune:
        words.append("--retune")
    if args.ki_table is not None:
        words += ["--ki-table", str(args.ki_table)]
    return " ".join(words)


def run(args: argparse.Namespace) -> int:
    if args.seeds < 1:
        raise ConfigError("command line", "--seeds", "must be >= 1")
    if args.workers < 1:
        raise ConfigError("command line", "--workers", "must be >= 1")
    if args.quick and args.retune:
        raise ConfigError("command line", "--retune", "not with --quick (re-tuning takes minutes)")
    started = time.monotonic()
    out: Path = args.out
    out.mkdir(parents=True, exist_ok=True)
    seeds = 1 if args.quick else args.seeds
    if args.retune:
        table, _ = tune_table(
            load_scenario("paper"),
            load_vehicle_params(),
            noise_grid(),
            range(5),
            base=EstimatorConfig(EstimatorKind.PI_EKF, pi_ekf=PiEkfGains(K_I=1.0)),
            workers=args.workers,
            command="roadest-can paper --retune (5 seeds, 13 R)",
        )
        write_ki_table(table, out / "ki_table.yaml")
    else:
        table = load_ki_table(args.ki_table or config_path("ki_table.yaml"))
    seed_list = list(range(args.first_seed, args.first_seed + seeds))
    the_plan = plan(table, seed_list, COMPARISON_SCENARIOS, BEYOND)
    records, traces = execute(the_plan, workers=args.workers)
    figure_files = write_figures(out, the_plan, traces, table, tuple(BEYOND))
    claims = check_claims(records, tuple(BEYOND))
    command = _command_line(args)
    meta: dict[str, object] = {
        "command": command,
        "seeds": seeds,
        "seed_list": seed_list,
        "ki_table": table.as_mapping(),
        "claims": [{"claim": c.claim, "measured": c.measured, "holds": c.holds} for c in claims],
    }
    write_json(out / "results.json", records, meta)
    write_markdown(
        out / "results.md",
        records,
        claims,
        command=command,
        seeds=seed_list,
        table=table,
        figure_files=figure_files,
    )
    for claim in claims:
        mark = {True: "agrees", False: "DOES NOT AGREE", None: "not measurable"}[claim.holds]
        print(f"[{mark}] {claim.claim}: {claim.measured}")
    print(
        f"wrote {out}/results.md, results.json and {len(figure_files)} figures "
        f"({len(records)} runs x {seeds} seeds, {time.monotonic() - started:.0f} s)"
    )
    return 0
