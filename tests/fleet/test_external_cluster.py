"""A real cluster: ``dask scheduler`` and two ``dask worker`` processes on 127.0.0.1, a fleet
with a corrupt log, and the worker replaying the longest log killed (SIGKILL) mid-task: the
scheduler runs that task again on the other worker, and every output still equals replay's.
On a scheduler that allows no failure the same kill is Dask's ``KilledWorker``: that log becomes
a row with the error, the run goes on, and a rerun redoes only the logs without current outputs."""

from __future__ import annotations

import os
import re
import shutil
import signal
import subprocess
import sys
import time
from collections.abc import Iterator
from pathlib import Path
from typing import IO

import pandas as pd
import pytest
from distributed import Client
from fleet_helpers import CORRUPT, GOOD_CANDUMP, ROOT, free_port, output_dir, replay_reference

from roadest_can.fleet.task import ESTIMATES_CSV, ESTIMATES_LOG, TEMP_MARK

pytestmark = pytest.mark.slow
DASK = str(Path(sys.executable).parent / "dask")
#: s of log of the task whose worker is killed: long enough to be seen running (a few s)
LONG_LOG_S = 90.0


class Cluster:
    def __init__(self, log_dir: Path, allowed_failures: int | None = None) -> None:
        #: Dask's own setting, read from the scheduler's environment (default 3 retries)
        self.env = dict(os.environ)
        if allowed_failures is not None:
            self.env["DASK_DISTRIBUTED__SCHEDULER__ALLOWED_FAILURES"] = str(allowed_failures)
        self.address = f"tcp://127.0.0.1:{free_port()}"
        self.dashboard_port = free_port()
        self.log_dir = log_dir
        self.procs: list[subprocess.Popen[bytes]] = []
        self._files: list[IO[bytes]] = []
        self.scheduler = self._spawn(
            "scheduler", DASK, "scheduler", "--host", "127.0.0.1",
            "--port", self.address.rsplit(":", 1)[1],
            "--dashboard-address", f"127.0.0.1:{self.dashboard_port}",
        )  # fmt: skip
        self.workers = [
            self._spawn(
                f"worker{k}",
                DASK,
                "worker",
                self.address,
                "--name",
                f"w{k}",
                "--host",
                "127.0.0.1",
                "--nworkers",
                "1",
                "--nthreads",
                "1",
                "--no-nanny",
                "--no-dashboard",
            )  # fmt: skip
            for k in range(2)
        ]

    def _spawn(self, name: str, *cmd: str) -> subprocess.Popen[bytes]:
        out = (self.log_dir / f"{name}.log").open("wb")
        self._files.append(out)
        proc = subprocess.Popen(cmd, cwd=ROOT, stdout=out, stderr=subprocess.STDOUT, env=self.env)
        self.procs.append(proc)
        return proc

    def wait_for_workers(self, n: int, timeout_s: float = 60.0) -> None:
        with Client(self.address, timeout="30s") as client:
            client.wait_for_workers(n, timeout=timeout_s)

    def close(self) -> None:
        for proc in reversed(self.procs):
            if proc.poll() is None:
                proc.terminate()
        for proc in self.procs:
            try:
                proc.wait(timeout=15)
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait()
        for file in self._files:
            file.close()


def _cluster(log_dir: Path, allowed_failures: int | None = None) -> Iterator[Cluster]:
    cluster = Cluster(log_dir, allowed_failures)
    try:
        cluster.wait_for_workers(2)
        yield cluster
    finally:
        cluster.close()


@pytest.fixture(scope="module")
def cluster(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Cluster]:
    yield from _cluster(tmp_path_factory.mktemp("cluster"))


@pytest.fixture
def strict_cluster(tmp_path: Path) -> Iterator[Cluster]:
    """A scheduler that gives up on a task the first time its worker dies."""
    (tmp_path / "strict_cluster").mkdir()
    yield from _cluster(tmp_path / "strict_cluster", allowed_failures=0)


@pytest.fixture(scope="module")
def fleet(fleet_dir: Path, tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The candump part of the fleet, its corrupt log, and one long log (tiled paper drives)."""
    sys.path.insert(0, str(ROOT))
    from benchmarks.loggen import write_log

    root = tmp_path_factory.mktemp("external_fleet")
    for name in (*GOOD_CANDUMP, CORRUPT):
        (root / name).parent.mkdir(exist_ok=True)
        shutil.copy(fleet_dir / name, root / name)
    (root / "carD").mkdir()
    write_log(root / "carD/long.log", LONG_LOG_S, channel="can0")
    return root


#: the keys a worker is running (a lambda: pickled by value, the workers cannot import tests)
_executing = lambda dask_worker: [str(ts.key) for ts in dask_worker.state.executing]  # noqa: E731


def _fleet_killing_the_long_logs_worker(cluster: Cluster, fleet: Path, out: Path) -> str:
    """Run the fleet on ``cluster``, SIGKILL the worker while it replays the long log; stderr."""
    fleet_proc = subprocess.Popen(
        [sys.executable, "-m", "roadest_can", "fleet", str(fleet), "--out", str(out),
         "--scheduler", cluster.address],
        cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
    )  # fmt: skip
    killed = None
    with Client(cluster.address, timeout="30s") as client:
        pids = client.run(os.getpid)
        deadline = time.monotonic() + 120.0
        while killed is None and time.monotonic() < deadline and fleet_proc.poll() is None:
            for address, keys in client.run(_executing).items():
                if any(k.startswith("replay-long.log-") for k in keys):
                    os.kill(pids[address], signal.SIGKILL)
                    killed = address
                    break
            else:
                time.sleep(0.02)
    _, stderr = fleet_proc.communicate(timeout=180)
    assert killed is not None, f"the long log's task was never seen running:\n{stderr}"
    assert fleet_proc.returncode == 0, stderr
    return stderr


def _done(stderr: str) -> tuple[int, int]:
    """(logs with complete outputs, logs failed) from the fleet's summary line. A log the killed
    worker had finished but whose result the client had not gathered yet is run again by Dask;
    that run finds the outputs complete and current and reuses them: replayed or reused, the log
    is done, and its outputs are checked against replay's below."""
    found = re.search(
        r"5 logs: (\d+) replayed, (\d+) reused \(outputs current\), (\d+) failed", stderr
    )
    assert found, stderr
    replayed, reused, failed = (int(g) for g in found.groups())
    return replayed + reused, failed


def test_fleet_on_a_cluster_survives_a_killed_worker(cluster, fleet, references, tmp_path):
    out = tmp_path / "out"
    stderr = _fleet_killing_the_long_logs_worker(cluster, fleet, out)
    dead = [w for w in cluster.workers if w.poll() is not None]
    assert len(dead) == 1 and dead[0].returncode == -signal.SIGKILL
    link = f"http://127.0.0.1:{cluster.dashboard_port}/status"
    assert f"dashboard at {link}" in stderr, stderr
    assert _done(stderr) == (4, 1), stderr

    table = pd.read_parquet(out / "fleet.parquet").set_index("source")
    assert table["error"].notna().sum() == 1
    assert ":5000: " in table.loc[str(fleet / CORRUPT), "error"]  # file:line: problem
    long_row = table.loc[str(fleet / "carD/long.log")]
    assert pd.isna(long_row["error"]) and long_row["duration_s"] > LONG_LOG_S
    expected = dict(
        references, **{"carD/long.log": replay_reference(fleet / "carD/long.log", tmp_path / "ref")}
    )
    for name in (*GOOD_CANDUMP, "carD/long.log"):
        log_out, csv_out = expected[name]
        out_dir = output_dir(out, fleet / name)
        assert (out_dir / ESTIMATES_LOG).read_bytes() == log_out, name
        assert (out_dir / ESTIMATES_CSV).read_bytes() == csv_out, name
    # the killed attempt's temporary files were cleared by the attempt that finished
    assert not list((out / "logs").rglob(f"*{TEMP_MARK}*"))


def test_a_log_whose_worker_dies_past_the_retries_is_a_row_with_killed_worker(
    strict_cluster, fleet, references, tmp_path
):
    out = tmp_path / "out"
    stderr = _fleet_killing_the_long_logs_worker(strict_cluster, fleet, out)
    assert _done(stderr) == (3, 2), stderr
    table = pd.read_parquet(out / "fleet.parquet").set_index("source")
    long_error = table.loc[str(fleet / "carD/long.log"), "error"]
    assert long_error.startswith("KilledWorker: "), long_error
    assert ":5000: " in table.loc[str(fleet / CORRUPT), "error"]
    for name in GOOD_CANDUMP:
        log_out, csv_out = references[name]
        assert (output_dir(out, fleet / name) / ESTIMATES_LOG).read_bytes() == log_out, name
        assert (output_dir(out, fleet / name) / ESTIMATES_CSV).read_bytes() == csv_out, name
    assert not (output_dir(out, fleet / "carD/long.log") / ESTIMATES_LOG).exists()

    # the rerun, on the surviving worker, redoes the long log and reuses the three others
    rerun = subprocess.run(
        [sys.executable, "-m", "roadest_can", "fleet", str(fleet), "--out", str(out),
         "--scheduler", strict_cluster.address],
        cwd=ROOT, capture_output=True, text=True, timeout=180,
    )  # fmt: skip
    assert rerun.returncode == 0, rerun.stderr
    assert re.search(r"5 logs: 1 replayed, 3 reused \(outputs current\), 1 failed", rerun.stderr)
    table = pd.read_parquet(out / "fleet.parquet").set_index("source")
    assert pd.isna(table.loc[str(fleet / "carD/long.log"), "error"])
    log_out, _ = replay_reference(fleet / "carD/long.log", tmp_path / "ref")
    assert (output_dir(out, fleet / "carD/long.log") / ESTIMATES_LOG).read_bytes() == log_out
