"""The gain search and the K_I table on objectives whose minimum is known."""

from __future__ import annotations

import math
from pathlib import Path

import pytest

from roadest_can.errors import ConfigError, InvalidInputError, RoadestError
from roadest_can.estimators.ki_table import KiPoint, KiTable, load_ki_table, write_ki_table
from roadest_can.experiments.tuning import GainSearch, minimise_gain


def _bowl(log10_opt: float, flat_below: float | None = None):
    """ISE-like objective: quadratic in log10 K_I, optionally flat (a plateau) for tiny gains."""

    def objective(k_i: float) -> float:
        x = math.log10(k_i)
        if flat_below is not None and x < flat_below:
            x = flat_below
        return 0.5 + (x - log10_opt) ** 2

    return objective


@pytest.mark.parametrize("log10_opt", [-4.3, -2.0, -0.7])
def test_search_finds_the_minimum_of_a_bowl(log10_opt: float) -> None:
    found = minimise_gain(_bowl(log10_opt), GainSearch(-6.0, 0.0, xatol=1e-3))
    assert math.log10(found.K_I) == pytest.approx(log10_opt, abs=5e-3)
    assert found.ise_theta == pytest.approx(0.5, abs=1e-4)
    assert not found.at_bound
    assert found.evaluations <= 9 + 40


def test_search_is_not_stuck_on_a_plateau_of_tiny_gains() -> None:
    # Brent started over the whole range would see equal values on the plateau; the scan does not.
    found = minimise_gain(_bowl(-1.0, flat_below=-3.0), GainSearch(-6.0, 0.0))
    assert math.log10(found.K_I) == pytest.approx(-1.0, abs=0.02)


def test_unstable_gains_score_the_penalty_and_are_avoided() -> None:
    def objective(k_i: float) -> float:
        if k_i > 10**-1.5:
            raise RoadestError("diverged")
        if k_i > 10**-1.8:
            return float("nan")
        return _bowl(-2.0)(k_i)

    found = minimise_gain(objective, GainSearch(-6.0, 0.0), penalty=1e6)
    assert math.log10(found.K_I) == pytest.approx(-2.0, abs=0.02)


def test_an_optimum_at_the_bound_is_flagged() -> None:
    found = minimise_gain(_bowl(1.0), GainSearch(-6.0, 0.0))
    assert found.at_bound
    assert math.log10(found.K_I) == pytest.approx(0.0, abs=0.03)


def test_bad_search_bounds_are_rejected() -> None:
    with pytest.raises(InvalidInputError):
        GainSearch(0.0, -1.0)
    with pytest.raises(InvalidInputError):
        GainSearch(scan_points=2)


def _table() -> KiTable:
    return KiTable(
        estimator="pi_ekf",
        scenario="paper",
        rate_hz=1000.0,
        seeds=(0, 1),
        command="roadest-can tune --seeds 2",
        k_i_unit="test unit",
        points=(KiPoint(0.001, 1e-2, 0.1), KiPoint(0.1, 1e-3, 0.2), KiPoint(1.0, 1e-4, 0.3)),
    )


def test_table_interpolates_log_k_in_log_r_and_holds_the_ends() -> None:
    table = _table()
    assert table.k_i_for(0.1) == pytest.approx(1e-3)
    assert table.k_i_for(0.01) == pytest.approx(10**-2.5)  # halfway in log between 1e-3 and 1e-1
    assert table.k_i_for(10**-0.5) == pytest.approx(10**-3.5)
    assert table.k_i_for(1e-6) == pytest.approx(1e-2)
    assert table.k_i_for(50.0) == pytest.approx(1e-4)
    with pytest.raises(InvalidInputError):
        table.k_i_for(0.0)
    with pytest.raises(InvalidInputError):
        table.k_i_for(float("nan"))


def test_table_round_trips_through_yaml(tmp_path: Path) -> None:
    path = tmp_path / "ki.yaml"
    write_ki_table(_table(), path)
    assert path.read_text().startswith("# K_I against")
    assert load_ki_table(path) == _table()


def test_a_bad_table_names_the_file_and_the_item(tmp_path: Path) -> None:
    path = tmp_path / "ki.yaml"
    path.write_text("estimator: pi_ekf\n")
    with pytest.raises(ConfigError, match="ki.yaml: command: missing"):
        load_ki_table(path)
    mapping = _table().as_mapping()
    mapping["points"][1]["R"] = 0.0001  # not ascending
    with pytest.raises(ConfigError, match="points"):
        KiTable.from_mapping(mapping, path)
    mapping["points"][1] = {"R": 0.1}
    with pytest.raises(ConfigError, match=r"points\[1\]"):
        KiTable.from_mapping(mapping, path)
