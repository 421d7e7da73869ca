"""K_I tuning on a short scenario: the table's gain is a minimum of the measured ISE."""

from __future__ import annotations

from pathlib import Path

import pytest
import yaml

from roadest_can.cli import main
from roadest_can.estimators.config import EstimatorConfig, PiEkfGains
from roadest_can.estimators.ki_table import load_ki_table
from roadest_can.estimators.kinds import EstimatorKind
from roadest_can.experiments.tune_ki import TuneJob, mean_ise, noise_grid, tune_table
from roadest_can.experiments.tuning import GainSearch
from roadest_can.physics.params import load_vehicle_params
from roadest_can.physics.scenario import load_scenario
from roadest_can.physics.simulator import simulate
from roadest_can.resources import scenario_path

SEARCH = GainSearch(-4.0, 0.0, scan_points=5, xatol=0.05, max_evaluations=12)


@pytest.fixture(scope="module")
def short_paper():
    """The paper scenario cut to 3.5 s: dry, then the step to wet at 2 s."""
    return load_scenario("paper").replace(duration_s=3.5)


def test_noise_grid_is_log_spaced() -> None:
    grid = noise_grid(1e-3, 1.0, 4)
    assert grid == pytest.approx((1e-3, 1e-2, 1e-1, 1.0))


def test_tuned_gain_is_a_minimum_of_the_ise(short_paper) -> None:
    params = load_vehicle_params()
    base = EstimatorConfig(EstimatorKind.PI_EKF, pi_ekf=PiEkfGains(K_I=1.0))
    table, found = tune_table(
        short_paper, params, [0.1], [0], base=base, search=SEARCH, workers=1, command="test"
    )
    (point,) = table.points
    assert not found[0].at_bound
    job = TuneJob(short_paper, params, 0.1, (0,), base, SEARCH)
    sims = [simulate(short_paper, params, noise_variance=0.1, seed=0)]
    assert mean_ise(job, sims, point.K_I) == pytest.approx(point.ise_theta, rel=1e-9)
    for factor in (0.3, 3.0):
        assert mean_ise(job, sims, point.K_I * factor) > point.ise_theta


def test_tune_command_writes_a_valid_table(tmp_path: Path, short_paper) -> None:
    scenario_file = tmp_path / "short.yaml"
    raw = yaml.safe_load(scenario_path("paper").read_text())
    scenario_file.write_text(yaml.safe_dump({**raw, "duration_s": short_paper.duration_s}))
    out = tmp_path / "ki.yaml"
    status = main(
        ["tune", "--scenario", str(scenario_file), "--R", "0.01", "1", "--seeds", "1",
         "--out", str(out), "--workers", "1", "--log10-min", "-4", "--log10-max", "0"]
    )  # fmt: skip
    assert status == 0
    table = load_ki_table(out)
    assert [p.R for p in table.points] == [0.01, 1.0]
    assert table.scenario == "short" and table.seeds == (0,)
    assert "--R 0.01 1" in table.command
    # more noise, smaller gain: the trade-off the paper's Fig. 6 shows
    assert table.points[1].K_I < table.points[0].K_I


def test_tune_command_rejects_bad_arguments(tmp_path: Path) -> None:
    assert main(["tune", "--R", "0", "--out", str(tmp_path / "x.yaml")]) == 2
    assert main(["tune", "--seeds", "0", "--out", str(tmp_path / "x.yaml")]) == 2
    assert not (tmp_path / "x.yaml").exists()
