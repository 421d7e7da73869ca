"""``roadest-can tune``: the K_I-versus-R table of the paper's Fig. 6 (eq. (20)).

    roadest-can tune [--scenario paper] [--R 0.1 ...] [--seeds 5] [--out configs/ki_table.yaml]
                     [--plot fig6.png] [--workers 2]

Without ``--R`` it tunes a log grid of ``--points`` values from 0.001 to 1. The table records the
scenario, the seeds and this command; ``EstimatorConfig(K_I=None)`` reads it.
"""

from __future__ import annotations

import argparse
import logging
import shlex
from pathlib import Path

from roadest_can.argtypes import finite_float, positive_float, positive_int, seed
from roadest_can.errors import ConfigError
from roadest_can.estimators.config import EstimatorConfig, PiEkfGains, Sensitivity
from roadest_can.estimators.ki_table import write_ki_table
from roadest_can.estimators.kinds import EstimatorKind
from roadest_can.experiments.tune_ki import noise_grid, tune_table
from roadest_can.experiments.tuning import GainSearch
from roadest_can.outfile import check_outputs
from roadest_can.physics.params import load_vehicle_params
from roadest_can.physics.scenario import load_scenario
from roadest_can.resources import data_root

log = logging.getLogger(__name__)


def add_subparser(subparsers: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    parser = subparsers.add_parser(
        "tune",
        help="tune the PI-EKF integral gain K_I against the noise variance R (Fig. 6)",
        description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("--scenario", default="paper", help="scenario name or YAML path")
    parser.add_argument(
        "--R",
        dest="noise_variances",
        type=positive_float,
        nargs="+",
        metavar="R",
        help="noise variances to tune [(rad/s)^2] (default: a log grid 0.001 .. 1)",
    )
    parser.add_argument(
        "--points", type=positive_int, default=13, help="points of the default R grid"
    )
    parser.add_argument(
        "--seeds", type=positive_int, default=5, help="noise seeds averaged per K_I"
    )
    parser.add_argument("--first-seed", type=seed, default=0, help="seeds are first-seed, +1, ...")
    parser.add_argument(
        "--out", type=Path, default=None, help="table to write (default configs/ki_table.yaml)"
    )
    parser.add_argument("--plot", type=Path, default=None, help="also plot the curve to this PNG")
    parser.add_argument("--workers", type=positive_int, default=2, help="worker processes across R")
    parser.add_argument(
        "--log10-min", type=finite_float, default=-5.0, help="search bound of log10 K_I"
    )
    parser.add_argument(
        "--log10-max", type=finite_float, default=1.0, help="search bound of log10 K_I"
    )
    parser.add_argument(
        "--sensitivity", choices=[s.value for s in Sensitivity], default=Sensitivity.SIGNED.value
    )
    parser.set_defaults(func=run)


def _command_line(args: argparse.Namespace) -> str:
    """The command that reproduces this table (recorded in it)."""
    words = ["roadest-can", "tune", "--scenario", str(args.scenario), "--seeds", str(args.seeds)]
    if args.first_seed:
        words += ["--first-seed", str(args.first_seed)]
    if args.noise_variances:
        words += ["--R", *(f"{r:g}" for r in args.noise_variances)]
    else:
        words += ["--points", str(args.points)]
    words += ["--log10-min", f"{args.log10_min:g}", "--log10-max", f"{args.log10_max:g}"]
    if args.sensitivity != "signed":
        words += ["--sensitivity", args.sensitivity]
    return shlex.join(words)


def run(args: argparse.Namespace) -> int:
    if args.seeds < 1:
        raise ConfigError("command line", "--seeds", "must be >= 1")
    if args.workers < 1:
        raise ConfigError("command line", "--workers", "must be >= 1")
    scenario = load_scenario(args.scenario)
    params = load_vehicle_params()
    rs = args.noise_variances or noise_grid(points=args.points)
    if any(not r > 0 for r in rs):
        raise ConfigError("command line", "--R", "noise variances must be > 0")
    seeds = list(range(args.first_seed, args.first_seed + args.seeds))
    out = args.out or data_root() / "configs" / "ki_table.yaml"
    # before minutes of tuning, not after; the scenario must not be the table it writes
    check_outputs([("--out", out), ("--plot", args.plot)], [("--scenario", scenario.source)])
    command = _command_line(args)
    gains = PiEkfGains(K_I=1.0, sensitivity=Sensitivity(args.sensitivity))
    base = EstimatorConfig(kind=EstimatorKind.PI_EKF, pi_ekf=gains)
    search = GainSearch(args.log10_min, args.log10_max, scan_points=13)
    table, found = tune_table(
        scenario,
        params,
        rs,
        seeds,
        base=base,
        search=search,
        workers=args.workers,
        command=command,
    )
    write_ki_table(table, out)
    for point, opt in zip(table.points, found, strict=True):
        flag = "  (at the search bound)" if opt.at_bound else ""
        print(f"R = {point.R:<9.4g} K_I = {point.K_I:<10.4g} ISE = {point.ise_theta:.4g}{flag}")
    print(f"wrote {out}")
    if args.plot is not None:
        from roadest_can.experiments.figures import plot_ki_curve

        print(f"wrote {plot_ki_curve(args.plot, table)}")
    return 0
