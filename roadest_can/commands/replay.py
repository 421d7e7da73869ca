"""``roadest-can replay``: the gateway over a recorded CAN log, deterministic and fast.

The outputs appear only when the replay is complete (written under a temporary name, then
renamed); an output that is the input, or ``--out`` equal to ``--csv``, is refused before anything
is read. A gap in the log longer than ``--max-gap`` ends a segment: no output for the gap, and
the estimator restarts after it; so does a timestamp going back. The summary line lists the
segments, the gaps and the frames whose timestamp is not a time.
"""

from __future__ import annotations

import argparse
import logging
import signal
import sys
from types import FrameType

from roadest_can.argtypes import duration_s
from roadest_can.gateway.config import GatewayConfig
from roadest_can.gateway.daemon import apply_vehicle_flags, config_for
from roadest_can.replay import DEFAULT_MAX_GAP_S, replay, stderr_progress

log = logging.getLogger(__name__)


def add_subparser(subparsers: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    parser = subparsers.add_parser(
        "replay",
        help="run the estimator over a candump log (or any python-can log)",
        description=__doc__,
    )
    parser.add_argument("log", metavar="IN.log", help="candump -L log (or .asc/.blf/.trc ...)")
    parser.add_argument("--out", required=True, metavar="OUT.log", help="candump log of estimates")
    add_config_options(parser)
    parser.add_argument("--csv", metavar="EST.csv", help="also write the estimates as CSV")
    parser.add_argument("--merge", action="store_true", help="write the input frames to OUT too")
    parser.add_argument(
        "--max-gap",
        type=duration_s,
        default=DEFAULT_MAX_GAP_S,
        metavar="S",
        help=f"a gap between frames longer than this ends a segment (default {DEFAULT_MAX_GAP_S:g}"
        " s)",
    )
    parser.add_argument("--quiet", action="store_true", help="no progress or summary")
    # each rejected frame is counted in the summary; logged (rate-limited) only with -v, as are
    # python-can's readers' notes on the lines they skip
    quiet = {
        "roadest_can.protocol": logging.ERROR,
        "roadest_can.gateway": logging.ERROR,
        "can": logging.ERROR,
    }
    parser.set_defaults(func=run, log_levels=quiet)


def _interrupted(signum: int, frame: FrameType | None) -> None:
    raise SystemExit(128 + signum)  # unwinds the replay: its partial outputs are removed


def add_config_options(parser: argparse.ArgumentParser) -> None:
    """The options that choose what a replay runs with (config, vehicle, signal map). ``fleet``
    takes the same ones through here: an option added here is an option of both."""
    parser.add_argument("--config", help="gateway YAML (default configs/gateway.yaml)")
    parser.add_argument("--vehicle", help="vehicle profile: a name in configs/vehicles/ or a YAML")
    parser.add_argument("--signal-map", help="signal-map YAML, overrides inputs.signal_map")


def config_from_args(args: argparse.Namespace) -> GatewayConfig:
    """The gateway config the options of :func:`add_config_options` select."""
    config, _ = config_for(args.config, None)
    return apply_vehicle_flags(config, args.vehicle, args.signal_map)


def run(args: argparse.Namespace) -> int:
    config = config_from_args(args)
    signal.signal(signal.SIGTERM, _interrupted)
    progress = stderr_progress if sys.stderr.isatty() and not args.quiet else None
    report = replay(
        args.log,
        args.out,
        config,
        csv_path=args.csv,
        merge=args.merge,
        progress=progress,
        max_gap_s=args.max_gap,
    )
    if progress is not None:
        print(file=sys.stderr)
    if not args.quiet:
        print(report.summary(), file=sys.stderr)
    return 0
