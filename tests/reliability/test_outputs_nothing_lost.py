"""Nothing lost: an output is never the input, never the other output, never half written."""

from __future__ import annotations

import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from reliability_helpers import assert_one_line_error, digest, digests, run_cli

from roadest_can.errors import InputFileError, UsageError
from roadest_can.outfile import AtomicFile, check_outputs
from roadest_can.replay import replay


@pytest.fixture
def work(tmp_path: Path, short_log: Path) -> Path:
    shutil.copy(short_log, tmp_path / "in.log")
    return tmp_path


@pytest.mark.parametrize(
    ("args", "needles"),
    [
        (["--out", "in.log"], ("--out: in.log is the input log in.log",)),
        (["--out", "./sub/../in.log"], ("is the input log",)),
        (["--out", "link.log"], ("--out: link.log is the input log",)),  # a symlink to the input
        (["--out", "hard.log"], ("--out: hard.log is the input log",)),  # a hard link
        (["--out", "est.log", "--csv", "in.log"], ("--csv: in.log is the input log",)),
        (["--out", "same.out", "--csv", "same.out"], ("--csv: same.out is also --out",)),
        (["--out", "nodir/est.log"], ("--out: nodir/est.log: directory nodir does not exist",)),
        (["--out", "sub"], ("--out: sub is a directory",)),
        (["--out", "est.log", "--csv", "in.log/x.csv"], ("--csv:", "is not a directory")),
    ],
)
def test_refused_outputs(work: Path, args: list[str], needles: tuple[str, ...]) -> None:
    (work / "sub").mkdir()
    (work / "link.log").symlink_to("in.log")
    os.link(work / "in.log", work / "hard.log")
    before = digests(work)
    result = run_cli(["replay", "in.log", *args], work)
    assert_one_line_error(result, "roadest-can replay: error:", *needles)
    assert digests(work) == before


def test_read_only_directory(work: Path) -> None:
    ro = work / "ro"
    ro.mkdir()
    ro.chmod(0o555)
    try:
        result = run_cli(["replay", "in.log", "--out", "ro/est.log"], work)
        if os.geteuid() == 0:  # root writes anyway: then the replay must simply succeed
            assert result.returncode == 0, result.stderr
            assert (ro / "est.log").stat().st_size > 0
        else:
            assert_one_line_error(result, "--out: ro/est.log: cannot write in directory ro")
    finally:
        ro.chmod(0o755)


@pytest.mark.skipif(not Path("/proc/self").is_dir(), reason="needs Linux's /proc")
def test_directory_nobody_can_create_files_in_is_refused_before_the_run(work: Path) -> None:
    """/proc passes os.access for root, but no file can be made in it: the check creates one."""
    result = run_cli(["replay", "in.log", "--out", "/proc/est.log"], work)
    assert_one_line_error(result, "--out: /proc/est.log: cannot write in directory /proc")


@pytest.mark.parametrize(
    ("args", "needle"),
    [
        (["--out", "sub"], "--out: sub is a directory"),
        (["--out", "nodir/ki.yaml"], "--out: nodir/ki.yaml: directory nodir does not exist"),
        (["--out", "ki.yaml", "--plot", "ki.yaml"], "--plot: ki.yaml is also --out"),
        (["--out", "ki.yaml", "--plot", "nodir/k.png"], "--plot: nodir/k.png: directory nodir"),
    ],
)
def test_tune_checks_its_outputs_before_tuning(work: Path, args: list[str], needle: str) -> None:
    (work / "sub").mkdir()
    before = digests(work)
    result = run_cli(["tune", "--points", "2", "--seeds", "1", *args], work, timeout_s=30.0)
    assert_one_line_error(result, "roadest-can tune: error:", needle)
    assert digests(work) == before


def test_existing_output_replaced_only_when_complete(work: Path, config) -> None:
    out = work / "est.log"
    out.write_text("the previous estimates\n")
    with pytest.raises(InputFileError):  # the input breaks at its last line: nothing replaced
        bad = work / "bad.log"
        bad.write_text((work / "in.log").read_text() + "(1001.0) vcan0 100#ZZ\n")
        replay(bad, out, config, csv_path=work / "est.csv")
    assert out.read_text() == "the previous estimates\n"
    assert not (work / "est.csv").exists()
    assert sorted(p.name for p in work.iterdir()) == ["bad.log", "est.log", "in.log"]
    report = replay(work / "in.log", out, config, csv_path=work / "est.csv")
    assert report.frames_out > 100 and out.read_text().count("\n") == report.frames_out
    assert (out.stat().st_mode & 0o777) == (0o666 & ~_umask())


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def test_sigterm_mid_replay_leaves_no_partial_output(tmp_path: Path, short_log: Path) -> None:
    """A replay killed by SIGTERM while writing: no file under the final name, no temporaries."""
    big = tmp_path / "big.log"
    lines = short_log.read_text().splitlines(keepends=True)
    with big.open("w") as f:  # 60 s of log: long enough to be interrupted mid-way
        for k in range(30):
            for line in lines:
                stamp, rest = line.split(" ", 1)
                f.write(f"({float(stamp[1:-1]) + 2.0 * k:.6f}) {rest}")
    before = digest(big)
    proc = subprocess.Popen(
        [sys.executable, "-m", "roadest_can", "replay", "big.log", "--out", "est.log",
         "--csv", "est.csv"],
        cwd=tmp_path, stderr=subprocess.PIPE, text=True,
    )  # fmt: skip
    try:
        _wait_for_partial(tmp_path, proc)
        proc.send_signal(signal.SIGTERM)
        _, err = proc.communicate(timeout=30)
    finally:
        proc.kill()
    if proc.returncode == 0:  # pragma: no cover - the machine finished 60 s of log first
        pytest.skip("the replay ended before the signal")
    assert proc.returncode == 128 + signal.SIGTERM, err
    assert "Traceback" not in err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["big.log"]
    assert digest(big) == before


def _wait_for_partial(directory: Path, proc: subprocess.Popen[str]) -> None:
    """Until the replay has written some output under its temporary name."""
    for _ in range(3000):
        parts = [p for p in directory.iterdir() if p.name.endswith(".part")]
        if parts and any(p.stat().st_size > 0 for p in parts):
            return
        if proc.poll() is not None:
            return
        time.sleep(0.01)


def test_check_outputs_direct(tmp_path: Path) -> None:
    src = tmp_path / "a.log"
    src.write_text("x")
    check_outputs([("--out", tmp_path / "b.log"), ("--csv", None)], [("log", src)])
    with pytest.raises(UsageError, match="--out"):
        check_outputs([("--out", src)], [("log", src)])
    with pytest.raises(UsageError, match="also --out"):
        check_outputs([("--out", tmp_path / "c"), ("--csv", tmp_path / "." / "c")])
    check_outputs([("--out", "/dev/null"), ("--csv", "/dev/null")])  # discarding twice is fine


def test_atomic_file_writes_devices_directly(tmp_path: Path) -> None:
    with AtomicFile("/dev/null") as out:
        out.file.write("discarded\n")
    with pytest.raises(RuntimeError), AtomicFile(tmp_path / "x.txt") as out:
        out.file.write("half")
        raise RuntimeError("interrupted")
    assert list(tmp_path.iterdir()) == []


def test_ecu_log_refuses_its_scenario_file(tmp_path: Path) -> None:
    from roadest_can.resources import scenario_path

    shutil.copy(scenario_path("paper"), tmp_path / "mine.yaml")
    before = digests(tmp_path)
    result = run_cli(["ecu", "--scenario", "mine.yaml", "--log", "mine.yaml"], tmp_path)
    assert_one_line_error(result, "--log: mine.yaml is the input --scenario")
    assert digests(tmp_path) == before


def test_score_json_refuses_the_log(work: Path) -> None:
    before = digests(work)
    result = run_cli(["score", "in.log", "--json", "in.log"], work)
    assert_one_line_error(result, "--json: in.log is the input log")
    assert digests(work) == before
