"""``roadest-can health``: exit 0 when the running gateway's status file is fresh and says running.

The container's HEALTHCHECK; also handy on a vehicle (``roadest-can health && echo ok``).
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

from roadest_can.argtypes import positive_float
from roadest_can.errors import InvalidInputError
from roadest_can.systemd.status_file import assess, read_status, status_path

DEFAULT_MAX_AGE_S = 10.0


def add_subparser(subparsers: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    parser = subparsers.add_parser(
        "health",
        help="check the running gateway through its status file (exit 0 healthy, 1 not)",
        description=__doc__,
    )
    parser.add_argument(
        "--status-file",
        type=Path,
        default=None,
        help="status file (default: $ROADEST_CAN_STATUS_FILE, else $RUNTIME_DIRECTORY/status.json, "
        "else $STATE_DIRECTORY/status.json, else /run/roadest-can/status.json)",
    )
    parser.add_argument(
        "--max-age",
        type=positive_float,
        default=DEFAULT_MAX_AGE_S,
        metavar="SECONDS",
        help=f"older status means unhealthy (default {DEFAULT_MAX_AGE_S:g})",
    )
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    path = args.status_file or status_path()
    try:
        status = read_status(path)
    except InvalidInputError as exc:  # exit 1, not the CLI's 2: Docker reserves 2 in healthchecks
        print(f"unhealthy: {exc}")
        return 1
    healthy, reason = assess(status, time.monotonic(), args.max_age)
    print(f"{'healthy' if healthy else 'unhealthy'}: {reason}")
    return 0 if healthy else 1
