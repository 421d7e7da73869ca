"""``roadest-can fleet``: replay many logs on Dask, one table of the road conditions they saw.

Each log is one task (the same replay as ``roadest-can replay``, so each log's outputs are
byte-identical to it); a log that cannot be replayed is a row with its error; a rerun reuses the
logs whose outputs are current. Needs the ``[fleet]`` extra (dask, distributed, pandas, pyarrow,
tqdm): ``pip install 'roadest-can[fleet]'``. docs/fleet.md has the details.
"""

from __future__ import annotations

import argparse
import logging
import os
import sys
import time
from pathlib import Path

from roadest_can.commands.replay import add_config_options, config_from_args
from roadest_can.errors import ConfigError

log = logging.getLogger(__name__)

#: modules of the [fleet] extra
EXTRA_MODULES = ("dask", "distributed", "pandas", "pyarrow", "tqdm", "matplotlib")


def add_subparser(subparsers: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    parser = subparsers.add_parser(
        "fleet",
        help="replay many logs on Dask into one fleet table",
        description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument(
        "logs",
        nargs="+",
        metavar="LOG_OR_DIR_OR_GLOB",
        help="log files, directories (searched recursively) or globs",
    )
    parser.add_argument(
        "--out",
        required=True,
        type=Path,
        metavar="DIR",
        help="output directory (per-log outputs under DIR/logs/)",
    )
    where = parser.add_mutually_exclusive_group()
    where.add_argument(
        "--scheduler",
        metavar="tcp://HOST:PORT",
        help="an existing Dask scheduler (default: a local cluster)",
    )
    where.add_argument(
        "--workers",
        type=int,
        default=os.cpu_count() or 1,
        metavar="N",
        help="local cluster worker processes, one thread each (default: one per core)",
    )
    parser.add_argument(
        "--dashboard",
        default=":8787",
        metavar="[HOST]:PORT",
        help="local cluster dashboard address (default :8787)",
    )
    add_config_options(parser)
    parser.add_argument("--quiet", action="store_true", help="no progress, address or summary")
    parser.set_defaults(func=run)


def _require_extra() -> None:
    import importlib.util

    missing = [m for m in EXTRA_MODULES if importlib.util.find_spec(m) is None]
    if missing:
        raise ConfigError(
            "fleet",
            "dependencies",
            f"{', '.join(missing)} not installed: pip install 'roadest-can[fleet]'",
        )


def run(args: argparse.Namespace) -> int:
    _require_extra()
    if args.verbose < 2:  # a local cluster's scheduler logs every worker's coming and going
        for name in ("distributed", "numexpr"):
            logging.getLogger(name).setLevel(logging.WARNING)
    from roadest_can.fleet.digest import config_digest
    from roadest_can.fleet.sources import find_logs
    from roadest_can.fleet.task import LogJob

    config = config_from_args(args)
    from roadest_can.gateway.assembly import build_core

    build_core(config)  # a bad profile or map: one error now, not one failed row per log
    out_dir: Path = args.out.resolve()
    sources = find_logs(args.logs, exclude=out_dir)  # bad arguments fail before Dask starts
    from roadest_can.fleet.engine import ClusterSpec, dashboard_link, open_client, run_jobs
    from roadest_can.fleet.progress import FleetProgress
    from roadest_can.fleet.report import FleetRun, write_outputs

    if args.verbose < 2:  # distributed sets its own logger's level when it is imported
        logging.getLogger("distributed").setLevel(logging.WARNING)

    out_dir.mkdir(parents=True, exist_ok=True)
    digest = config_digest(config)
    jobs = [LogJob(source, out_dir, config, digest) for source in sources]
    spec = ClusterSpec(
        scheduler=args.scheduler, workers=args.workers, dashboard_address=args.dashboard
    )
    started = time.perf_counter()
    with open_client(spec) as client:
        workers = len(client.scheduler_info()["workers"])
        link = dashboard_link(client)
        if not args.quiet:
            where = args.scheduler or f"local cluster, {workers} worker(s)"
            print(f"fleet: {len(jobs)} logs on {where}", file=sys.stderr)
            if link:
                print(f"fleet: Dask dashboard at {link}", file=sys.stderr)
        progress = FleetProgress(len(jobs), quiet=args.quiet)
        try:
            outcomes = run_jobs(client, jobs, progress.update)
        finally:
            progress.close()
        rpc = client.scheduler
        assert rpc is not None and rpc.address is not None  # open_client's client is connected
        scheduler = str(rpc.address)
    wall_s = time.perf_counter() - started
    run_info = FleetRun(outcomes, workers, wall_s, scheduler)
    write_outputs(out_dir, run_info)
    if not args.quiet:
        print(
            f"fleet: {len(outcomes)} logs: {run_info.replayed} replayed, {run_info.reused} reused "
            f"(outputs current), {run_info.failed} failed; {wall_s:.1f} s; "
            f"table {out_dir / 'fleet.parquet'}, summary {out_dir / 'fleet.md'}",
            file=sys.stderr,
        )
    return 0
