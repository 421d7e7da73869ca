"""The measured figures in docs/ are the rendering of the committed benchmark results."""

from __future__ import annotations

import copy
import json

from benchmarks import report
from benchmarks.common import ROOT

RESULTS = ROOT / "benchmarks" / "results.json"
DOC = ROOT / "docs" / "results" / "benchmarks.md"


def _committed() -> dict:
    return json.loads(RESULTS.read_text())


def test_committed_doc_is_the_rendering_of_the_committed_results() -> None:
    # a figure edited by hand in the doc, or results.json rerun without `--report`, fails here
    assert DOC.read_text(encoding="utf-8") == report.render(_committed())


def test_a_missed_target_says_no_and_an_unmeasured_figure_has_no_row() -> None:
    results = _committed()
    missed = copy.deepcopy(results)
    missed["sections"]["codec"]["target_met"] = False
    del missed["sections"]["replay"]["long_log"]
    text = report.render(missed)
    gate_row = next(line for line in text.splitlines() if line.startswith("| gate, one"))
    assert gate_row.endswith("| **no** |")
    assert "generated hour" not in text
    assert "generated hour" in report.render(results)


def test_a_section_without_a_curated_table_lists_its_recorded_targets() -> None:
    results = {"sections": {"newthing": {"target_met": True, "x": 1.0}}}
    assert "| newthing: target_met | | | | yes |" in report.render(results)
