"""Fixtures of the fleet tests (the helpers are in ``fleet_helpers``)."""

from __future__ import annotations

from pathlib import Path

import pytest
from fleet_helpers import GOOD, make_fleet, replay_reference


@pytest.fixture(scope="session")
def fleet_dir(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The fleet of :func:`fleet_helpers.make_fleet`, made once per session."""
    return make_fleet(tmp_path_factory.mktemp("fleet"), tmp_path_factory.mktemp("scratch"))


@pytest.fixture(scope="session")
def references(fleet_dir: Path, tmp_path_factory: pytest.TempPathFactory) -> dict[str, tuple]:
    """``roadest-can replay`` outputs of every good log of the fleet, by relative name."""
    scratch = tmp_path_factory.mktemp("references")
    return {name: replay_reference(fleet_dir / name, scratch / name) for name in GOOD}
