"""Command line: ``roadest-can <subcommand>``.

Subcommands are discovered one module each in :mod:`roadest_can.commands` (as cantools does with
its subparsers): a module defines ``add_subparser(subparsers)`` which registers its parser and sets
``func`` to a callable taking the parsed arguments and returning an exit status.
Logging is configured here and nowhere else.

Every command fails the same way: a bad input (a file, a key, a flag) is one line on stderr,
``roadest-can <command>: error: <what>: <problem>``, and exit status 2; a traceback only with
``-vv``. Unexpected errors are one line too (exit status 1), with the hint to rerun with ``-vv``.
"""

from __future__ import annotations

import argparse
import importlib
import logging
import pkgutil
import re
import sys
from typing import NoReturn

from roadest_can import __version__, buildinfo, commands
from roadest_can.errors import RoadestError, one_line

log = logging.getLogger(__name__)

#: reStructuredText markup of the docstrings used as help texts: ``:class:`~a.B``` and ``x``
_RST_ROLE = re.compile(r":[a-z]+:`~?([^`]*?)`")
_RST_LITERAL = re.compile(r"``([^`]*)``")


def plain_text(text: str) -> str:
    """Help text without reStructuredText markup (module docstrings double as help)."""
    text = _RST_ROLE.sub(lambda m: m.group(1).rsplit(".", 1)[-1], text)
    return _RST_LITERAL.sub(r"\1", text)


class Parser(argparse.ArgumentParser):
    """argparse with plain-text help and a one-line error (``prog: error: ...``, exit 2)."""

    def error(self, message: str) -> NoReturn:
        self.exit(2, f"{self.prog}: error: {message} (see {self.prog} --help)\n")

    def format_help(self) -> str:
        return plain_text(super().format_help())

    def format_usage(self) -> str:
        return plain_text(super().format_usage())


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
    parser = Parser(prog="roadest-can", description="Tire/road friction estimation on a CAN bus.")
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
    try:
        args = parser.parse_args(argv)
    except SystemExit as exc:  # a bad flag (its one line is printed), --help, --version
        return exc.code if isinstance(exc.code, int) else 2
    configure_logging(args.verbose)
    if not args.verbose:  # a command's noisy loggers, quiet unless -v (e.g. replay's gate)
        for name, level in getattr(args, "log_levels", {}).items():
            logging.getLogger(name).setLevel(level)
    if not getattr(args, "func", None):  # a usage error like any other: one line on stderr
        names = sorted(
            m.name.replace("_", "-")
            for m in pkgutil.iter_modules(commands.__path__)
            if not m.name.startswith("_")
        )
        print(
            f"roadest-can: error: a command is required: one of {', '.join(names)} "
            "(see roadest-can --help)",
            file=sys.stderr,
        )
        return 2
    prog = f"roadest-can {args.command}"
    try:
        return int(args.func(args) or 0)
    except RoadestError as exc:
        if args.verbose >= 2:
            log.exception("%s failed", prog)
        print(f"{prog}: error: {one_line(str(exc))}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        return 130
    except OSError as exc:  # a file or device the command could not use (named by the error)
        if args.verbose >= 2:
            log.exception("%s failed", prog)
        print(f"{prog}: error: {one_line(_os_error_text(exc))}", file=sys.stderr)
        return 2
    except Exception as exc:  # a bug: still one line, the traceback with -vv
        if args.verbose >= 2:
            raise
        text = " ".join(str(exc).split()) or "no detail"
        print(
            f"{prog}: internal error: {type(exc).__name__}: {text} (rerun with -vv for the "
            "traceback)",
            file=sys.stderr,
        )
        return 1


def _os_error_text(exc: OSError) -> str:
    problem = exc.strerror or str(exc)
    return f"{exc.filename}: {problem}" if exc.filename else problem
