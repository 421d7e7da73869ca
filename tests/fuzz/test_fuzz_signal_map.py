"""Fuzzing the signal-map loader: a damaged or mistyped map is a ConfigError naming the file and
the key, never another exception."""

from __future__ import annotations

import copy
import shutil
from pathlib import Path
from typing import Any

import pytest
import yaml
from fuzzing import corpus, fuzz_settings
from hypothesis import given
from hypothesis import strategies as st

from roadest_can.errors import ConfigError
from roadest_can.protocol import load_signal_map

DATA = Path(__file__).parent.parent / "protocol" / "data"
VALID = yaml.safe_load((DATA / "production_style.yaml").read_text())

scalars = st.one_of(
    st.none(), st.booleans(), st.integers(-(2**70), 2**70),
    st.floats(allow_nan=True, allow_infinity=True), st.text(max_size=12),
    st.sampled_from(["km/h", "rpm", "N m", "sum", "crc8", "COUNTER", "WHEEL_SPEEDS", "1e9"]),
)  # fmt: skip


def _containers(inner: st.SearchStrategy[Any]) -> st.SearchStrategy[Any]:
    return st.lists(inner, max_size=3) | st.dictionaries(st.text(max_size=8), inner, max_size=3)


values = st.recursive(scalars, _containers, max_leaves=6)


def _paths(node: Any, prefix: tuple[Any, ...] = ()) -> list[tuple[Any, ...]]:
    out = [prefix] if prefix else []
    if isinstance(node, dict):
        for key, value in node.items():
            out += _paths(value, (*prefix, key))
    elif isinstance(node, list):
        for i, value in enumerate(node):
            out += _paths(value, (*prefix, i))
    return out


@st.composite
def mutated_map(draw: st.DrawFn) -> str:
    doc = copy.deepcopy(VALID)
    for _ in range(draw(st.integers(1, 4))):
        paths = _paths(doc)
        if not paths:
            break
        path = draw(st.sampled_from(paths))
        parent = doc
        for key in path[:-1]:
            parent = parent[key]
        action = draw(st.sampled_from(["replace", "delete", "add"]))
        if action == "replace":
            parent[path[-1]] = draw(values)
        elif action == "delete" and isinstance(parent, dict):
            del parent[path[-1]]
        elif isinstance(parent, dict):
            parent[draw(st.text(min_size=1, max_size=8))] = draw(values)
    text = yaml.safe_dump(doc, sort_keys=False)
    if draw(st.booleans()):  # damage the text too: where the YAML parser breaks
        cut = draw(st.integers(0, len(text)))
        text = text[:cut] + draw(st.text(max_size=8)) + text[cut + draw(st.integers(0, 4)) :]
    return text


@pytest.fixture(scope="module")
def workdir(tmp_path_factory: pytest.TempPathFactory) -> Path:
    directory = tmp_path_factory.mktemp("signal_maps")
    shutil.copy(DATA / "production_style.dbc", directory)
    return directory


def check_loads_or_config_error(path: Path) -> None:
    try:
        load_signal_map(path)
    except ConfigError as exc:
        # it names the map, or the DBC the map names, with the key and the problem
        assert exc.source and exc.item and exc.problem and "\n" not in str(exc)


@fuzz_settings(default_examples=50)  # each input parses its DBC with cantools: the slow part
@given(mutated_map())
def test_mutated_signal_maps_load_or_fail_cleanly(workdir: Path, text: str) -> None:
    path = workdir / "map.yaml"
    path.write_text(text, encoding="utf-8", errors="surrogatepass")
    check_loads_or_config_error(path)


@pytest.mark.parametrize("path", corpus("signal_maps"), ids=lambda p: p.name)
def test_corpus_of_signal_maps_that_once_crashed(workdir: Path, path: Path) -> None:
    target = workdir / path.name
    shutil.copy(path, target)
    check_loads_or_config_error(target)
