"""`roadest-can paper --quick` writes every output file; records have the contract keys."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from roadest_can.cli import main

RECORD_KEYS = {
    "estimator", "scenario", "R", "K_I", "ise_theta", "rmse_v", "rmse_z", "final_theta_error",
    "settling_time_s",
}  # fmt: skip
FIGURES = (
    "fig4_theta_noiseless.png", "fig5_theta_R0.1.png", "fig6_ki_vs_R.png",
    "fig7_states_KI_for_R0.1.png", "fig8_states_KI_for_R1.png", "fig9_states_KI_for_R0.01.png",
    "compare_paper.png", "compare_paper_traction.png", "compare_ice_patch.png",
    "compare_brake_to_standstill.png",
)  # fmt: skip


@pytest.mark.slow
def test_quick_paper_run_writes_all_files(tmp_path: Path) -> None:
    out = tmp_path / "results"
    assert main(["paper", "--quick", "--out", str(out)]) == 0
    for name in FIGURES:
        assert (out / name).stat().st_size > 10_000, name
        assert (out / name).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    doc = json.loads((out / "results.json").read_text())
    assert doc["seeds"] == 1
    runs = doc["runs"]
    assert all(RECORD_KEYS <= set(run) for run in runs)
    combos = {(r["estimator"], r["scenario"], r["R"]) for r in runs}
    for kind in ("pi_ekf", "pi_ekf_paper", "passivity", "augmented_ekf", "change_ekf"):
        for scenario in ("paper", "paper_traction", "ice_patch", "brake_to_standstill"):
            assert (kind, scenario, 0.1) in combos
    assert ("passivity", "paper", 0.0) in combos and ("pi_ekf", "paper", 0.0) in combos
    assert ("pi_ekf[K_I for R=1]", "paper", 0.1) in combos
    assert ("pi_ekf[K_I for R=0.01]", "paper", 0.1) in combos
    text = (out / "results.md").read_text()
    assert "roadest-can paper --out" in text and "--quick" in text
    assert text.count("\n| ") >= len(runs) + len(doc["claims"])


def test_paper_rejects_bad_arguments(tmp_path: Path) -> None:
    assert main(["paper", "--out", str(tmp_path), "--seeds", "0"]) == 2
    assert main(["paper", "--out", str(tmp_path), "--quick", "--retune"]) == 2
    assert not (tmp_path / "results.md").exists()
