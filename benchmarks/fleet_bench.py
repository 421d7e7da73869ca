"""Figure 5: fleet replay on Dask: throughput with 1 and 2 workers, Dask's overhead, memory.

On ``logs`` generated logs of ``log_s`` each (:mod:`benchmarks.loggen`, 8 of 10 minutes; quick: 2 of
12 s), with the default config, each measured into a fresh output directory (nothing reused):

* ``bare_loop``: :func:`roadest_can.replay.replay` called once per log in this process (the
  estimates log and CSV, as the fleet writes them): the work itself.
* ``workers_1``/``workers_2``: the logs on a ``LocalCluster`` of 1 and of 2 worker processes (one
  thread each), timed from the first submit to the last result (the cluster's start-up is
  reported apart), the two interleaved, twice each, the faster run of each reported: hours of
  log per wall-clock minute, the peak RSS of each worker process, and the fleet task's own work
  per log besides replay (digests, CSV summary, renames).

Dask's overhead per log is the 1-worker run's wall time outside its tasks (Dask's task stream
gives each task's compute time on the worker) divided by the logs, against one log's replay time
in the same run: both come from one run, so the machine's load moves them together. Against the
bare loop (``(workers_1 - bare_loop) / logs``) the runs are minutes apart, and on a shared machine
that difference is mostly the load's. The scaling ratio is ``workers_1 / workers_2`` (target >=
1.8 on 2 cores); the load average is recorded with the figures.
"""

from __future__ import annotations

import os
import resource
import shutil
import time
from typing import Any

from distributed import get_task_stream

from benchmarks.common import OUT_DIR, ratio
from benchmarks.loggen import write_log
from roadest_can.fleet.digest import config_digest
from roadest_can.fleet.engine import ClusterSpec, open_client, run_jobs
from roadest_can.fleet.sources import find_logs
from roadest_can.fleet.task import LogJob
from roadest_can.gateway.config import load_gateway_config
from roadest_can.replay import replay


def _peak_rss_mb() -> float:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


def _fleet(jobs: list[LogJob], workers: int) -> dict[str, Any]:
    started = time.perf_counter()
    with open_client(ClusterSpec(workers=workers, dashboard_address="127.0.0.1:0")) as client:
        client.wait_for_workers(workers)
        ready = time.perf_counter()
        with get_task_stream(client) as stream:
            outcomes = run_jobs(client, jobs)
        wall_s = time.perf_counter() - ready
        rss = client.run(_peak_rss_mb)
    failed = [o.row["error"] for o in outcomes if o.row["error"]]
    if failed:
        raise RuntimeError(f"fleet benchmark: a log failed: {failed[0]}")
    log_s = sum(float(o.row["duration_s"]) for o in outcomes)
    compute_s = [
        sum(s["stop"] - s["start"] for s in task["startstops"] if s["action"] == "compute")
        for task in stream.data
    ]
    replay_s = [float(o.row["replay_wall_s"]) for o in outcomes]
    return {
        "workers": workers,
        "cluster_start_s": ready - started,
        "wall_s": wall_s,
        "log_hours_per_wall_minute": (log_s / 3600.0) / (wall_s / 60.0),
        "task_compute_s": sum(compute_s),  # inside the tasks, as the workers timed them
        "replay_s": sum(replay_s),  # of which replay() itself
        "tasks": len(compute_s),
        "peak_rss_mb_per_worker": sorted(rss.values()),
    }


def run(quick: bool) -> dict[str, Any]:
    logs, log_s, repeat = (2, 12.0, 1) if quick else (8, 600.0, 2)
    root = OUT_DIR / "fleet"
    shutil.rmtree(root, ignore_errors=True)
    (root / "logs").mkdir(parents=True)
    first = root / "logs" / "log00.log"
    info = write_log(first, log_s)
    for k in range(1, logs):  # the same drive under other names: one task each
        os.link(first, root / "logs" / f"log{k:02d}.log")
    config = load_gateway_config()
    digest = config_digest(config)
    sources = find_logs([str(root / "logs")])

    def jobs(name: str) -> list[LogJob]:
        out = root / name
        shutil.rmtree(out, ignore_errors=True)
        out.mkdir()
        return [LogJob(source, out, config, digest) for source in sources]

    bare_out = root / "bare"
    bare_out.mkdir()
    started = time.perf_counter()
    for source in sources:
        stem = bare_out / source.path.stem
        replay(source.path, f"{stem}.log", config, csv_path=f"{stem}.csv")
    bare_s = time.perf_counter() - started

    # 1 and 2 workers interleaved, ``repeat`` times each: the least disturbed run of each counts
    # (a shared machine's load comes and goes over minutes)
    runs: dict[int, list[dict[str, Any]]] = {1: [], 2: []}
    for _ in range(repeat):
        for workers in (1, 2):
            runs[workers].append(_fleet(jobs(f"workers_{workers}"), workers))
    one, two = (min(runs[n], key=lambda r: r["wall_s"]) for n in (1, 2))
    reference = (bare_out / "log00.csv").read_bytes()
    csvs = list((root / "workers_2" / "logs").rglob("estimates.csv"))
    same = len(csvs) == logs and all(p.read_bytes() == reference for p in csvs)
    per_log_bare_s = bare_s / logs
    per_log_replay_s = one["replay_s"] / logs
    dask_s = (one["wall_s"] - one["task_compute_s"]) / logs
    results: dict[str, Any] = {
        "logs": logs,
        "log_s": info["duration_s"],
        "frames_per_log": info["frames"],
        "cores": os.cpu_count(),
        "bare_loop_s": bare_s,
        "bare_log_hours_per_wall_minute": (logs * info["duration_s"] / 3600.0) / (bare_s / 60.0),
        "workers_1": one,
        "workers_2": two,
        "repeat": repeat,
        "wall_s_of_every_run": {f"workers_{n}": [r["wall_s"] for r in runs[n]] for n in (1, 2)},
        "scaling_2_vs_1": ratio(one["wall_s"], two["wall_s"]),
        # Dask's own time per log: the 1-worker run's wall time outside its tasks (scheduling,
        # transfers, results), against one task's replay, both from the same run
        "dask_overhead_per_log_s": dask_s,
        "dask_overhead_fraction_of_log_replay": dask_s / per_log_replay_s,
        # the fleet task's own work per log besides replay (digests, CSV summary, renames)
        "task_overhead_per_log_s": (one["task_compute_s"] - one["replay_s"]) / logs,
        # separate sequential runs: these move with the machine's load between them
        "vs_bare_loop_per_log_s": (one["wall_s"] - bare_s) / logs,
        "vs_bare_loop_fraction": (one["wall_s"] - bare_s) / logs / per_log_bare_s,
        "outputs_equal_bare_replay": same,
        "targets": "scaling >= 1.8 with 2 workers; Dask overhead < 5 % of a 10-min log's replay",
        "scaling_target_met": ratio(one["wall_s"], two["wall_s"]) >= 1.8,
        "overhead_target_met": dask_s / per_log_replay_s < 0.05,
        "load_average_end": list(os.getloadavg()),
    }
    shutil.rmtree(root, ignore_errors=True)  # 8 x 40 MB of logs and as much of outputs
    return results
