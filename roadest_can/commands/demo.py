"""``roadest-can demo``: virtual ECU + gateway on an in-process bus, live view, plot and summary."""

from __future__ import annotations

import argparse
import dataclasses
import sys
from pathlib import Path

from roadest_can.gateway.daemon import config_for
from roadest_can.physics.scenario import load_scenario


def add_subparser(subparsers: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    parser = subparsers.add_parser(
        "demo", help="the embedded default: ECU + gateway, scored", description=__doc__
    )
    parser.add_argument("--scenario", default="paper", help="scenario name or YAML path")
    parser.add_argument(
        "--bus",
        default="virtual:roadest-demo",
        help="INTERFACE:CHANNEL (socketcan:vcan0 where one exists)",
    )
    parser.add_argument("--config", help="gateway YAML (default configs/gateway.yaml)")
    parser.add_argument("--out", default="out/demo", type=Path, help="plot and summary go here")
    parser.add_argument(
        "--no-live",
        action="store_true",
        help="no live terminal line (none anyway when stderr is not a terminal)",
    )
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from roadest_can.demo import run_demo

    config, _ = config_for(args.config, args.bus)
    config = dataclasses.replace(
        config,
        state=dataclasses.replace(
            config.state, file=None, status_file=str(args.out / "status.json")
        ),
        loop=dataclasses.replace(config.loop, stats_interval_s=0.0),
    )
    scenario = load_scenario(args.scenario)
    live = not args.no_live and sys.stderr.isatty()  # the live line redraws itself with \r
    score, plot, summary = run_demo(scenario, config, args.out, live=live)
    print(
        f"theta ISE {score.ise_theta:.4f} s, RMS error {score.rms_theta_error:.4f} over "
        f"{score.estimates} estimates"
    )
    print(f"plot:    {plot}")
    print(f"summary: {summary} ({summary.with_suffix('.md')})")
    return 0
