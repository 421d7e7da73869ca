"""Fuzzing the log readers: damaged logs of every format the replay reads give frames or the one
documented error (:class:`InputFileError` naming the file), nothing else, and end."""

from __future__ import annotations

import io
import string
from pathlib import Path

import pytest
from fuzzing import PYTHON_CAN_FORMATS, corpus, fuzz_settings
from hypothesis import given
from hypothesis import strategies as st

from roadest_can.canlog import LogStats, iter_candump, iter_log
from roadest_can.errors import InputFileError

SUFFIXES = ("log", *PYTHON_CAN_FORMATS)


def read_all(path: Path) -> int:
    """Read ``path`` to its end: CAN frames, or the documented error (and nothing else)."""
    frames = 0
    try:
        for frame in iter_log(path):
            assert 0 <= frame.arbitration_id <= 0x1FFFFFFF
            assert len(frame.data) <= 64
            frames += 1
    except InputFileError as exc:
        assert str(path) in str(exc) and "\n" not in str(exc)
    return frames


@pytest.fixture(scope="module")
def scratch(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return tmp_path_factory.mktemp("fuzz")


@st.composite
def damaged(draw: st.DrawFn, seed: bytes) -> bytes:
    """``seed`` truncated, with bytes replaced and inserted: where parsers break."""
    data = bytearray(seed[: draw(st.integers(0, len(seed)))] if draw(st.booleans()) else seed)
    for _ in range(draw(st.integers(0, 6))):
        if not data:
            break
        data[draw(st.integers(0, len(data) - 1))] = draw(st.integers(0, 255))
    if draw(st.booleans()):
        at = draw(st.integers(0, len(data)))
        data[at:at] = draw(st.binary(max_size=64))
    return bytes(data)


@pytest.mark.parametrize("suffix", SUFFIXES)
@fuzz_settings()
@given(data=st.data())
def test_damaged_logs_read_or_fail_cleanly(seed_logs, scratch, suffix, data) -> None:
    blob = data.draw(damaged(seed_logs[suffix]))
    path = scratch / f"fuzzed.{suffix}"
    path.write_bytes(blob)
    read_all(path)


HEX = "0123456789ABCDEFabcdef"
_stamp = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True).map(lambda t: f"({t})"),
    st.sampled_from(["(1000.000000)", "()", "(", "(1e400)", "(-0)", "(0x10)", "1000.0"]),
    st.text(string.printable, max_size=12),
)
_frame_id = st.one_of(st.text(HEX, min_size=1, max_size=9), st.text(max_size=4))
_sep = st.sampled_from(["#", "##", "#R", "##1", "#r", "", "###"])
_payload = st.one_of(st.text(HEX, max_size=140), st.text(max_size=10))


@st.composite
def candump_line(draw: st.DrawFn) -> str:
    parts = [draw(_stamp), draw(st.sampled_from(["vcan0", "can1", "", "x y"])),
             draw(_frame_id) + draw(_sep) + draw(_payload)]  # fmt: skip
    if draw(st.booleans()):
        parts.append(draw(st.sampled_from(["R", "T", "extra"])))
    return " ".join(parts)


@fuzz_settings()
@given(st.lists(candump_line(), min_size=1, max_size=20), st.sampled_from(["\n", "\r\n", "\r"]))
def test_candump_lines_parse_or_name_their_line(lines: list[str], newline: str) -> None:
    text = newline.join(lines)
    for ids in (None, {0x100, 0x101}):
        stats = LogStats()
        count = 0
        try:
            for frame in iter_candump(io.StringIO(text), ids, stats, "fuzz.log"):
                assert 0 <= frame.arbitration_id <= 0x1FFFFFFF and len(frame.data) <= 64
                count += 1
        except InputFileError as exc:
            assert exc.path == "fuzz.log" and exc.line is not None and exc.line >= 1
        assert stats.skipped + count <= len(text.splitlines()) + 1


@pytest.mark.parametrize("path", corpus("logs"), ids=lambda p: p.name)
def test_corpus_of_logs_that_once_crashed(path: Path) -> None:
    read_all(path)
