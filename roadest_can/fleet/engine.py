"""The Dask side of a fleet run: a client, one task per log, results as they complete.

``--scheduler tcp://HOST:8786`` joins an existing cluster (``dask scheduler`` and ``dask worker``
processes that can import roadest-can and see the logs and the output directory at the same
paths); without it a :class:`distributed.LocalCluster` runs on this machine, one worker process
per core by default with one thread each (replay is pure Python: threads would share one GIL).

A worker that dies while replaying a log (killed, out of memory, a crash in compiled code) is
noticed by the scheduler, which runs the task again on another worker, up to Dask's
``distributed.scheduler.allowed-failures`` (3) times; a log that kills that many workers becomes
a row with the error. Every other failure is caught inside the task (:mod:`.task`).
"""

from __future__ import annotations

import contextlib
import logging
import os
import uuid
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass

from distributed import Client, LocalCluster, as_completed

from roadest_can.errors import ConfigError
from roadest_can.fleet.task import LogJob, LogOutcome, base_row, output_name, run_job

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class ClusterSpec:
    scheduler: str | None = None  #: address of an existing scheduler; None: a LocalCluster
    workers: int = os.cpu_count() or 1  #: LocalCluster worker processes (one thread each)
    dashboard_address: str = ":8787"  #: LocalCluster dashboard (another port if taken)
    connect_timeout_s: float = 10.0


@contextlib.contextmanager
def open_client(spec: ClusterSpec) -> Iterator[Client]:
    """A client on the scheduler of ``spec``, or on a LocalCluster started for the run."""
    if spec.scheduler is not None:
        try:
            client = Client(spec.scheduler, timeout=f"{spec.connect_timeout_s}s")
        except (OSError, TimeoutError, ValueError) as exc:
            raise ConfigError("--scheduler", spec.scheduler, f"cannot connect: {exc}") from None
        with client:
            yield client
        return
    if spec.workers < 1:
        raise ConfigError("--workers", str(spec.workers), "must be at least 1")
    with (
        LocalCluster(
            n_workers=spec.workers,
            threads_per_worker=1,
            processes=True,
            dashboard_address=spec.dashboard_address,
            silence_logs=logging.WARNING,
        ) as cluster,
        Client(cluster) as client,
    ):
        yield client


def dashboard_link(client: Client) -> str | None:
    """The dashboard's address when the scheduler serves one (bokeh installed)."""
    services = client.scheduler_info().get("services", {})
    return client.dashboard_link if "dashboard" in services else None


def run_jobs(
    client: Client, jobs: Sequence[LogJob], on_done: Callable[[LogOutcome], None] | None = None
) -> list[LogOutcome]:
    """One task per job; ``on_done`` for each outcome as it arrives; outcomes in job order."""
    run_id = uuid.uuid4().hex[:8]
    futures = {
        client.submit(
            run_job, job, key=f"replay-{output_name(job.source.path)}-{run_id}", pure=False
        ): k
        for k, job in enumerate(jobs)
    }
    outcomes: list[LogOutcome | None] = [None] * len(jobs)
    for future in as_completed(futures):
        k = futures[future]
        try:
            outcome = future.result()
        except Exception as exc:  # KilledWorker after the retries, or a broken worker
            log.warning("%s: %s", jobs[k].source.path, exc)
            outcome = LogOutcome(base_row(jobs[k], f"{type(exc).__name__}: {exc}"), reused=False)
        future.release()
        outcomes[k] = outcome
        if on_done is not None:
            on_done(outcome)
    return [o for o in outcomes if o is not None]
