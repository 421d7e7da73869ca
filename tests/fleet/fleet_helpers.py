"""Helpers of the fleet tests: a small fleet of generated logs, reference replays, the CLI.

The fleet (``fleet_dir``): vehicle ``carA`` with two virtual-ECU candump logs (one gzipped),
``carB`` with a third, a corrupt one (a garbage line in the middle) and a truncated gzip one,
and ``carC`` with the same short 100 Hz drive in every other format python-can reads (ASC, BLF,
TRC, CSV, MF4 where asammdf is installed, a gzipped BLF, and a BLF file named ``.log``: its format
comes from its content).
"""

from __future__ import annotations

import fcntl
import gzip
import importlib.util
import os
import shutil
import socket
import struct
import subprocess
import sys
import termios
from pathlib import Path

import can

from roadest_can import cli
from roadest_can.ecu.player import write_log
from roadest_can.ecu.traffic import TrafficConfig, generate
from roadest_can.physics.params import load_vehicle_params
from roadest_can.physics.scenario import load_scenario

ROOT = Path(__file__).resolve().parents[2]
#: epoch seconds of the first frame of the fleet's logs (2023-11-14 22:13:20 UTC)
START_S = 1_700_000_000.0
GOOD_CANDUMP = ("carA/paper.log", "carA/ice_patch.log.gz", "carB/traction.log")
#: MF4 needs python-can's mf4 extra (asammdf): make test runs these tests in .venv-mf4 too
HAVE_MF4 = importlib.util.find_spec("asammdf") is not None
FORMATS = ("carC/drive.asc", "carC/drive.blf", "carC/drive.trc", "carC/drive.csv",
           "carC/drive.blf.gz", "carC/blf_named.log")  # fmt: skip
FORMATS += ("carC/drive.mf4",) if HAVE_MF4 else ()
GOOD = GOOD_CANDUMP + FORMATS
CORRUPT = "carB/corrupt.log"
TRUNCATED = "carB/truncated.log.gz"
#: line of the corrupt log that holds the garbage
CORRUPT_LINE = 5000


def _frames(scenario: str, start_s: float, rate_hz: float | None = None) -> list[can.Message]:
    traffic = TrafficConfig(input_rate_hz=rate_hz, start_time_s=start_s, channel="can0")
    return list(generate(load_scenario(scenario), load_vehicle_params(), traffic))


def _gzip(src: Path, dst: Path, keep_bytes: int | None = None) -> None:
    data = gzip.compress(src.read_bytes(), mtime=0)
    dst.write_bytes(data if keep_bytes is None else data[:keep_bytes])


def make_fleet(root: Path, scratch: Path) -> Path:
    """Write the fleet under ``root`` (``scratch``: a directory for intermediate files)."""
    for vehicle in ("carA", "carB", "carC"):
        (root / vehicle).mkdir()
    write_log(_frames("paper", START_S), root / "carA/paper.log")
    write_log(_frames("ice_patch", START_S + 600.0), scratch / "ice_patch.log")
    _gzip(scratch / "ice_patch.log", root / "carA/ice_patch.log.gz")
    write_log(_frames("paper_traction", START_S + 1200.0), root / "carB/traction.log")
    lines = (root / "carA/paper.log").read_text().splitlines(keepends=True)
    lines[CORRUPT_LINE - 1] = "\x00\x17 logger lost power here \xff\n"
    (root / CORRUPT).write_text("".join(lines))
    _gzip(root / "carA/paper.log", root / TRUNCATED, keep_bytes=60_000)
    drive = _frames("paper", START_S + 1800.0, rate_hz=100.0)
    for name in ("drive.asc", "drive.blf", "drive.trc", "drive.csv") + (("drive.mf4",) * HAVE_MF4):
        with can.Logger(str(root / "carC" / name)) as logger:
            for msg in drive:
                logger.on_message_received(msg)
    _gzip(root / "carC/drive.blf", root / "carC/drive.blf.gz")
    shutil.copy(root / "carC/drive.blf", root / "carC/blf_named.log")
    return root


def replay_reference(log: Path, out_dir: Path, *config_args: str) -> tuple[bytes, bytes]:
    """The estimates log and CSV of ``roadest-can replay LOG`` (the command, run in-process)."""
    out_dir.mkdir(parents=True, exist_ok=True)
    out, est = out_dir / "ref.log", out_dir / "ref.csv"
    status = cli.main(["replay", str(log), "--out", str(out), "--csv", str(est), "--quiet",
                       *config_args])  # fmt: skip
    assert status == 0
    return out.read_bytes(), est.read_bytes()


def run_fleet(
    *args: str, tty: bool = False, timeout_s: float = 180.0
) -> subprocess.CompletedProcess[str]:
    """``roadest-can fleet ARGS`` in a child process; ``tty``: its stderr is a terminal (a
    pseudo-terminal read here), else a pipe."""
    cmd = [sys.executable, "-m", "roadest_can", "fleet", *args]
    env = dict(os.environ, PYTHONUNBUFFERED="1", COLUMNS="120")
    if not tty:
        done = subprocess.run(cmd, cwd=ROOT, env=env, capture_output=True, text=True,
                              timeout=timeout_s, check=False)  # fmt: skip
        assert done.returncode == 0, done.stderr
        return done
    master, slave = os.openpty()
    fcntl.ioctl(slave, termios.TIOCSWINSZ, struct.pack("HHHH", 24, 120, 0, 0))  # 24 x 120
    proc = subprocess.Popen(cmd, cwd=ROOT, env=env, stdout=subprocess.PIPE, stderr=slave)
    os.close(slave)
    chunks = []
    while True:
        try:
            chunk = os.read(master, 65536)
        except OSError:  # EIO: the child closed its end
            break
        if not chunk:
            break
        chunks.append(chunk)
    os.close(master)
    stdout = proc.stdout.read().decode() if proc.stdout else ""
    if proc.stdout:
        proc.stdout.close()
    proc.wait(timeout=timeout_s)
    stderr = b"".join(chunks).decode(errors="replace")
    assert proc.returncode == 0, stderr
    return subprocess.CompletedProcess(cmd, proc.returncode, stdout, stderr)


def free_port() -> int:
    with socket.socket() as sock:
        sock.bind(("127.0.0.1", 0))
        return int(sock.getsockname()[1])


def output_dir(out: Path, log: Path) -> Path:
    from roadest_can.fleet.task import output_name

    return out / "logs" / output_name(log.resolve())
