"""Hostile logs through ``roadest-can replay`` as a process: one clear line and exit 2, or a correct
result; never a traceback, never a hang, never an input changed, never a partial output."""

from __future__ import annotations

import random
from pathlib import Path

import pytest
from reliability_helpers import assert_one_line_error, digests, run_cli

GOOD_LINE = "(1000.000000) vcan0 100#EE000F6612\n"  # a WheelSpeed frame (CRC fine)


def _random_bytes(seed: int, size: int = 3000) -> bytes:
    return random.Random(seed).randbytes(size)


def _head(log: Path, lines: int) -> str:
    with log.open() as f:
        return "".join(next(f) for _ in range(lines))


# name -> (file name, content, needles of the one error line)
BAD_LOGS: dict[str, tuple[str, bytes | str, tuple[str, ...]]] = {
    "inf_timestamp": ("inf.log", "(inf) vcan0 100#EE000F6612\n", ("inf.log:1:", "not a time")),
    "nan_timestamp": ("nan.log", "(nan) vcan0 100#EE000F6612\n", ("nan.log:1:", "not a time")),
    "negative_timestamp": (
        "neg.log",
        "(-5.0) vcan0 100#EE000F6612\n",
        ("neg.log:1:", "not a time"),
    ),
    "empty": ("empty.log", "", ("empty.log:", "no CAN frames")),
    "blank_lines": ("blank.log", "\n\n  \n", ("blank.log:", "no CAN frames")),
    "urandom_candump": ("rnd.log", _random_bytes(1), ("rnd.log:1:", "not a candump -L line")),
    "bad_hex": ("hex.log", GOOD_LINE + "(1000.001) vcan0 100#ZZ\n", ("hex.log:2:", "bad field")),
    "odd_hex": ("odd.log", "(1000.0) vcan0 100#EE0\n", ("odd.log:1:", "bad field")),
    "no_hash": ("nohash.log", "(1000.0) vcan0 100EE00\n", ("nohash.log:1:", "<id>#<data>")),
    "huge_line": ("huge.log", "A" * 200_000 + "\n", ("huge.log:1:", "not a candump -L line")),
    "oversized_payload": (
        "big.log",
        "(1000.0) vcan0 100##0" + "00" * 65 + "\n",
        ("big.log:1:", "at most 64"),
    ),  # fmt: skip
    "urandom_blf": ("rnd.blf", _random_bytes(2), ("rnd.blf:", "unreadable blf")),
    "text_as_blf": ("text.blf", "not a blf file at all\n", ("text.blf:", "unreadable blf")),
    "urandom_asc": ("rnd.asc", _random_bytes(3), ("rnd.asc:", "unreadable asc")),
    "garbage_asc": ("garbage.asc", "garbage\n", ("garbage.asc:", "no CAN frames")),
    "urandom_trc": ("rnd.trc", _random_bytes(4), ("rnd.trc:", "unreadable trc")),
    "garbage_trc": ("garbage.trc", "garbage here\n", ("garbage.trc:", "no CAN frames")),
    "urandom_csv": ("rnd.csv", _random_bytes(5), ("rnd.csv:", "unreadable csv")),
    "urandom_db": ("rnd.db", _random_bytes(6), ("rnd.db:", "unreadable sqlite")),
    # a gzip header on random bytes: the stream breaks where it is looked into
    "urandom_gz": (
        "rnd.log.gz",
        b"\x1f\x8b\x08\x00" + _random_bytes(7),
        ("rnd.log.gz:", "cannot read"),
    ),
    # the format comes from the content; a suffix and content that say nothing known are refused
    "unknown_format": (
        "log.xyz",
        "hello, not a log\n",
        ("log.xyz:", "not a CAN log python-can reads"),
    ),
    "foreign_ids_only": (
        "foreign.log",
        "(1000.0) vcan0 200#0011\n(1000.1) vcan0 201#00\n",
        ("foreign.log:", "none of its 2 frames is on an input id", "signal map"),
    ),  # fmt: skip
}


@pytest.mark.parametrize("case", sorted(BAD_LOGS))
def test_bad_log_is_one_line_and_exit_2(tmp_path: Path, case: str) -> None:
    name, content, needles = BAD_LOGS[case]
    data = content.encode() if isinstance(content, str) else content
    (tmp_path / name).write_bytes(data)
    (tmp_path / "est.log").write_text("previous output\n")  # must survive a failed run
    before = digests(tmp_path)
    result = run_cli(["replay", name, "--out", "est.log", "--csv", "est.csv"], tmp_path)
    assert_one_line_error(result, "roadest-can replay: error:", *needles)
    assert digests(tmp_path) == before  # nothing changed, nothing new (no partial output)


def test_truncated_last_line_names_its_line(tmp_path: Path, short_log: Path) -> None:
    text = _head(short_log, 40)
    (tmp_path / "cut.log").write_text(text + text.splitlines()[0][:21])
    result = run_cli(["replay", "cut.log", "--out", "est.log"], tmp_path)
    assert_one_line_error(result, "cut.log:41:", "no '<id>#<data>'")
    assert not (tmp_path / "est.log").exists()


@pytest.mark.parametrize("log", ["missing.log", "a_directory.log", "/dev/zero.log"])
def test_log_that_is_no_file(tmp_path: Path, log: str) -> None:
    (tmp_path / "a_directory.log").mkdir()
    if log == "/dev/zero.log":  # a device under a log's name: must not be read without end
        (tmp_path / "zero.log").symlink_to("/dev/zero")
        log = "zero.log"
    result = run_cli(["replay", log, "--out", "est.log"], tmp_path)
    problem = {"missing.log": "file not found", "a_directory.log": "is a directory"}
    assert_one_line_error(result, f"{log}:", problem.get(log, "not a regular file"))


def test_absurd_timestamp_mid_log_is_a_segment_not_hours_of_output(
    tmp_path: Path, short_log: Path
) -> None:
    """One frame stamped 1e7 s amid a 2 s log: a gap out and a step back, not 1e7 s of ticks."""
    lines = short_log.read_text().splitlines(keepends=True)
    half = len(lines) // 2
    hostile = lines[:half] + ["(10000000.000000) vcan0 100#EE000F6612\n"] + lines[half:]
    (tmp_path / "hostile.log").write_text("".join(hostile))
    before = digests(tmp_path)
    result = run_cli(["replay", "hostile.log", "--out", "est.log"], tmp_path)
    assert result.returncode == 0, result.stderr
    summary = result.stderr.splitlines()[-1]
    assert "3 segments (1 gap without output" in summary and "1 step back" in summary
    road = [ln for ln in (tmp_path / "est.log").read_text().splitlines() if " 300#" in ln]
    assert len(road) <= 2.0 / 0.010 + 10  # the log covers 2 s at 10 ms, plus the lone frame
    assert {k: v for k, v in digests(tmp_path).items() if k != "est.log"} == before
