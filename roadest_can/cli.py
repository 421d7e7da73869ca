"""Command line: ``roadest-can <subcommand>``.

Subcommands are discovered one module each in :mod:`roadest_can.commands` (as cantools does with
its subparsers): a module defines ``add_subparser(subparsers)`` which registers its parser and sets
``func`` to a callable taking the parsed arguments and returning an exit status.
Logging is configured here and nowhere else.
"""

from __future__ import annotations

import argparse
import importlib
import logging
import pkgutil
import sys

from roadest_can import __version__, buildinfo, commands
from roadest_can.errors import RoadestError

log = logging.getLogger(__name__)


def version_text() -> str:
    """``roadest-can 0.1.0 (compiled hot path: 14 of 14 modules)``: how this install was built."""
    flags = buildinfo.compiled_modules().values()
    return f"roadest-can {__version__} (compiled hot path: {sum(flags)} of {len(flags)} modules)"


def build_parser(only: str | None = None) -> argparse.ArgumentParser:
    """The parser with every subcommand, or only with ``only`` (a module name of commands/).

    Loading just the command being run keeps start-up light: the daemon does not import the
    tuning and plotting stack (scipy, matplotlib) that other commands need, which matters most
    on small gateways and in the emulated test VM.
    """
    parser = argparse.ArgumentParser(
        prog="roadest-can", description="Tire/road friction estimation on a CAN bus."
    )
    parser.add_argument("--version", action="version", version=version_text())
    parser.add_argument(
        "-v", "--verbose", action="count", default=0, help="more log output (-vv for debug)"
    )
    subparsers = parser.add_subparsers(dest="command", metavar="COMMAND")
    for info in sorted(pkgutil.iter_modules(commands.__path__), key=lambda m: m.name):
        if info.name.startswith("_") or (only is not None and info.name != only):
            continue
        try:
            module = importlib.import_module(f"{commands.__name__}.{info.name}")
        except ImportError as exc:  # an optional extra is missing: keep the other commands
            log.debug("command %s unavailable: %s", info.name, exc)
            continue
        module.add_subparser(subparsers)
    return parser


def configure_logging(verbosity: int) -> None:
    level = logging.WARNING - 10 * min(verbosity, 2) if verbosity else logging.INFO
    logging.basicConfig(
        level=level,
        format="%(asctime)s %(levelname)s %(name)s: %(message)s",
        stream=sys.stderr,
    )


def _command_module(argv: list[str]) -> str | None:
    """The commands/ module named by the first non-option argument, if there is one."""
    names = {m.name for m in pkgutil.iter_modules(commands.__path__)}
    for arg in argv:
        if not arg.startswith("-"):
            name = arg.replace("-", "_")
            return name if name in names and not name.startswith("_") else None
    return None


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    parser = build_parser(_command_module(argv))
    args = parser.parse_args(argv)
    configure_logging(args.verbose)
    if not getattr(args, "func", None):
        parser.print_help()
        return 2
    try:
        return int(args.func(args) or 0)
    except RoadestError as exc:
        print(f"roadest-can {args.command}: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        return 130
