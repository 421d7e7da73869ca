"""A representative subset of scripts/hostile_inputs.py (its cases marked ``fast``): each hostile
command line ends promptly with exit 2 and one line naming the file or key, or succeeds with a
correct result; no input changes. The full table is docs/results/hostile_inputs.md."""

from __future__ import annotations

import importlib.util
import sys
from collections.abc import Iterator
from pathlib import Path
from types import ModuleType

import pytest

SCRIPT = Path(__file__).resolve().parents[2] / "scripts" / "hostile_inputs.py"


def _load() -> ModuleType:
    spec = importlib.util.spec_from_file_location("hostile_inputs", SCRIPT)
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module  # dataclasses look their module up by name
    spec.loader.exec_module(module)
    return module


hostile = _load()
FAST = [c for c in hostile.cases() if c.fast]


@pytest.fixture(scope="module")
def case_root(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Path]:
    root = tmp_path_factory.mktemp("hostile")
    hostile.build_inputs(root)
    yield root


def test_the_subset_covers_every_group() -> None:
    groups = {c.group for c in hostile.cases()} - {"fleet", "other", "signal"}
    assert groups <= {c.group for c in FAST}
    assert 15 <= len(FAST) <= 40


@pytest.mark.parametrize("case", FAST, ids=lambda c: f"{c.group}: {c.name}")
def test_hostile_case_keeps_the_rule(case_root: Path, case: object) -> None:
    out = case_root / "out"
    for sub in out.iterdir():
        hostile._remove(sub)
    result = hostile.run_case(case, case_root)
    assert not result.problem, (result.problem, result.returncode, result.stderr[-1500:])
