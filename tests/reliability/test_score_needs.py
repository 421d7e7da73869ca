"""``roadest-can score`` says what it needs instead of printing NaN."""

from __future__ import annotations

from pathlib import Path

from reliability_helpers import assert_one_line_error, run_cli


def test_score_without_simtruth_says_to_merge(tmp_path: Path, short_log: Path) -> None:
    est = tmp_path / "est.log"
    merged = tmp_path / "merged.log"
    assert (
        run_cli(["replay", str(short_log), "--out", str(est), "--quiet"], tmp_path).returncode == 0
    )
    result = run_cli(["score", str(est)], tmp_path)
    assert_one_line_error(result, "est.log: no SimTruth frames (0x7F0)", "--merge")
    assert "nan" not in result.stdout
    replayed = run_cli(["replay", str(short_log), "--merge", "--out", str(merged), "--quiet"],
                       tmp_path)  # fmt: skip
    assert replayed.returncode == 0
    scored = run_cli(["score", str(merged)], tmp_path)
    assert scored.returncode == 0, scored.stderr
    assert scored.stdout.startswith("theta ISE ") and " 0 SimTruth" not in scored.stdout


def test_score_without_estimates_says_to_replay(tmp_path: Path, short_log: Path) -> None:
    result = run_cli(["score", str(short_log)], tmp_path)
    assert_one_line_error(result, "0 RoadEstimate frames (0x300)", "roadest-can replay")
