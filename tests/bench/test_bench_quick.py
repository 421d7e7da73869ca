"""The benchmarks run (briefly) and their fast paths equal the reference paths. No timed asserts."""

from __future__ import annotations

import io
import json
import os
import random
import subprocess
import sys
from pathlib import Path

import pytest
from cantools.autosar.end_to_end import compute_profile2_crc

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT))

from benchmarks import estimator_step  # noqa: E402
from benchmarks.common import paper_inputs  # noqa: E402
from roadest_can.buildinfo import COMPILED_MODULES  # noqa: E402
from roadest_can.canlog import iter_candump, parse_line  # noqa: E402
from roadest_can.protocol.dbc import roadest_db  # noqa: E402
from roadest_can.protocol.e2e import protect  # noqa: E402
from roadest_can.protocol.layout import compile_decoder, compile_encoder  # noqa: E402

pytestmark = pytest.mark.slow


def test_quick_benchmark_runs_and_checks_agree(tmp_path: Path) -> None:
    out = tmp_path / "quick.json"
    subprocess.run(
        [sys.executable, str(ROOT / "benchmarks" / "run.py"), "--quick", "--out", str(out)],
        cwd=ROOT, check=True, timeout=420,
    )  # fmt: skip
    results = json.loads(out.read_text())
    sections = results["sections"]
    assert results["machine"]["cores"] >= 1 and results["machine"]["cpu_model"]
    est = sections["estimator"]
    assert est["agreement"]["theta_max_abs_diff_vs_filterpy"] < 1e-9
    assert est["agreement"]["state_max_abs_diff_vs_numpy"] < 1e-9
    for name in ("pi_ekf", "passivity", "augmented_ekf", "filterpy_ekf", "numpy_ekf"):
        assert est["estimators"][name]["step_us"] > 0
    assert sections["codec"]["agreement"] == {"decode_mismatches": 0, "encode_mismatches": 0}
    replay = sections["replay"]
    assert replay["long_log"]["frames"] > replay["side_by_side"]["frames"] > 0
    fleet = sections["fleet"]
    assert fleet["outputs_equal_bare_replay"]
    assert fleet["workers_2"]["log_hours_per_wall_minute"] > 0
    assert replay["compiled_vs_interpreted"]["outputs_identical"]
    assert replay["compiled_vs_interpreted"]["compiled_modules"] == (
        0 if os.environ.get("ROADEST_CAN_COMPILE") == "0" else len(COMPILED_MODULES)
    )
    live = sections["live"]
    main = live["main"]
    assert main["inputs_accepted"] > 0 and "lateness_us" in main and "latency_ms" in main
    assert main["receive"] == "loop" and live["main_thread_mode"]["receive"] == "thread"
    for spread in live["main_runs"].values():
        assert spread["runs"] == len(spread["cpu_share_each"]) >= 1
    assert live["main_thread_mode"]["no_drop"] and main["no_drop"]
    idle = sections["live"]["idle_1khz_loop"]
    assert 0.0 < idle["cpu_share_of_one_core"] < 1.0 and idle["lateness_p99_us"] > 0.0
    work = sections["live"]["core_work_per_tick"]
    assert work["ticks"] > 10_000 and work["cpu_us_per_tick"] > 0.0
    car = sections["vehicle"]
    assert car["step"]["vehicle_ekf_step_us"] > 0 and car["step"]["pi_ekf_step_us"] > 0
    assert car["replay"]["outputs_identical_compiled_vs_interpreted"]
    assert car["replay"]["input_frames_accepted"] > 0 and car["replay"]["frames_out"] > 0
    long = car["replay"]["long"]
    assert long["input_frames_accepted"] > 0 and long["frames_out"] > 0
    assert 0.0 < long["start_up_cpu_s"] < long["replay_cpu_s"]
    for run in (*car["live"]["loop_100hz_runs"], car["live"]["loop_1khz"]):
        assert run["inputs_accepted"] == run["inputs_sent"] > 0 and run["rejected"] == 0
        assert run["road_estimates_received"] > 0


def test_pi_ekf_equals_filterpy_and_numpy_runs_of_its_equations() -> None:
    runs = estimator_step.trajectories(paper_inputs()[:3000])
    for peer in ("filterpy", "numpy"):
        worst = max(
            abs(a - b)
            for ours, theirs in zip(runs["pi_ekf"], runs[peer], strict=True)
            for a, b in zip(ours, theirs, strict=True)
        )
        assert worst < 1e-9, peer


@pytest.mark.parametrize("name", [m.name for m in roadest_db().messages])
def test_compiled_layouts_equal_cantools(name: str) -> None:
    message = roadest_db().get_message_by_name(name)
    names = [s.name for s in message.signals]
    decode = compile_decoder(message, names)
    encode = compile_encoder(message)
    assert decode is not None and encode is not None
    rng = random.Random(7)
    for _ in range(2000):
        payload = rng.randbytes(message.length)
        assert decode(payload) == message.decode(payload, decode_choices=False)
        values = {
            s.name: rng.uniform(s.minimum, s.maximum)
            if not isinstance(s.conversion.scale, int)
            else rng.randint(int(s.minimum), int(s.maximum))
            for s in message.signals
        }
        assert encode(values) == message.encode(values, scaling=True, padding=False, strict=True)


def test_protect_equals_cantools_crc() -> None:
    rng = random.Random(3)
    for _ in range(2000):
        payload = rng.randbytes(rng.randint(2, 8))
        data_id = rng.randint(0, 255)
        out = protect(payload, rng.randint(0, 15), data_id)
        assert out[0] == compute_profile2_crc(bytes(out), data_id)


def test_fast_candump_reader_equals_parse_line() -> None:
    rng = random.Random(5)
    lines = []
    for k in range(3000):
        kind = rng.random()
        data = rng.randbytes(rng.randint(0, 8)).hex().upper()
        stamp = f"({1700000000 + k * 0.001:.6f})"
        if kind < 0.7:
            lines.append(f"{stamp} vcan0 {rng.randint(0, 0x7FF):03X}#{data}\n")
        elif kind < 0.8:
            lines.append(f"{stamp} can1 {rng.randint(0, 0x1FFFFFFF):08X}#{data}\n")
        elif kind < 0.9:
            lines.append(f"{stamp} vcan0 {rng.randint(0, 0x7FF):03X}##{rng.randint(0, 3)}{data}\n")
        else:
            lines.append(f"{stamp} vcan0 {rng.randint(0, 0x7FF):03X}#R{rng.randint(0, 8)}\n")
    text = "".join(lines)
    expected = [parse_line(line) for line in lines]
    assert list(iter_candump(io.StringIO(text))) == expected
    wanted = {0x100, 0x101, 0x7F0}
    filtered = [
        f for f in expected
        if f is not None and (f.is_extended_id or f.is_fd or f.is_error_frame
                              or f.arbitration_id in wanted)
    ]  # fmt: skip
    kept = list(iter_candump(io.StringIO(text), wanted))
    assert kept == filtered
