"""A FIFO as replay's input (``candump -L can0 > fifo``): read once a writer sends, an error
naming the FIFO when no writer ever sends (a plain open would wait for ever)."""

from __future__ import annotations

import os
import threading
from pathlib import Path

import pytest
from reliability_helpers import assert_one_line_error, run_cli

from roadest_can.errors import InputFileError
from roadest_can.logformat import FIFO_WAIT_S, open_fifo_text


def _fifo(tmp_path: Path) -> Path:
    path = tmp_path / "candump.fifo"
    os.mkfifo(path)
    return path


def _writer(fifo: Path, data: bytes) -> threading.Thread:
    """A thread that opens ``fifo`` for writing (blocks until a reader opens it) and writes."""

    def write() -> None:
        with fifo.open("wb") as out:
            out.write(data)

    thread = threading.Thread(target=write, daemon=True)
    thread.start()
    return thread


def test_no_writer_is_an_error_naming_the_fifo_after_the_wait(tmp_path: Path) -> None:
    fifo = _fifo(tmp_path)
    with pytest.raises(InputFileError, match=r"candump\.fifo: FIFO: no writer sent anything"):
        open_fifo_text(fifo, wait_s=0.05)


def test_a_writer_that_sends_is_read_to_its_end(tmp_path: Path) -> None:
    fifo = _fifo(tmp_path)
    lines = b"(1.000000) vcan0 123#00\n(1.001000) vcan0 124#01\n"
    writer = _writer(fifo, lines)
    try:
        with open_fifo_text(fifo, wait_s=30.0) as text:
            assert text.read() == lines.decode()
    finally:
        writer.join(timeout=30.0)


def test_replay_of_a_fifo_equals_replay_of_the_file(tmp_path: Path, short_log: Path) -> None:
    fifo = _fifo(tmp_path)
    writer = _writer(fifo, short_log.read_bytes())
    try:
        piped = run_cli(["replay", str(fifo), "--out", str(tmp_path / "piped.log")], tmp_path)
    finally:
        writer.join(timeout=30.0)
    assert piped.returncode == 0, piped.stderr
    direct = run_cli(["replay", str(short_log), "--out", str(tmp_path / "direct.log")], tmp_path)
    assert direct.returncode == 0, direct.stderr
    assert (tmp_path / "piped.log").read_bytes() == (tmp_path / "direct.log").read_bytes()


def test_replay_of_a_fifo_nobody_writes_ends_with_one_line(tmp_path: Path) -> None:
    fifo = _fifo(tmp_path)
    result = run_cli(["replay", str(fifo), "--out", str(tmp_path / "out.log")], tmp_path,
                     timeout_s=FIFO_WAIT_S + 30.0)  # fmt: skip
    assert_one_line_error(result, str(fifo), "no writer sent anything")
    assert not (tmp_path / "out.log").exists()
