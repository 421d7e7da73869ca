"""The paper's claims as measured properties, with the committed K_I table (configs/ki_table.yaml).

Shortened runs of the paper scenario (dry, the 2 s step to wet, 2 s on wet), where the claims are
about the estimate's noise and its response to the step. If one of these fails, the measurement
contradicts the paper: report it in results.md, do not bend the test.
"""

from __future__ import annotations

import pytest

from roadest_can.estimators.config import EstimatorConfig, PiEkfGains, make_estimator
from roadest_can.estimators.ki_table import load_ki_table
from roadest_can.estimators.kinds import EstimatorKind
from roadest_can.experiments.run import run_estimator
from roadest_can.physics.params import load_vehicle_params
from roadest_can.physics.scenario import load_scenario
from roadest_can.physics.simulator import simulate
from roadest_can.resources import config_path

PI_EKF = EstimatorKind.PI_EKF

SEEDS = (0, 1, 2)
R = 0.1


@pytest.fixture(scope="module")
def sims():
    params = load_vehicle_params()
    scenario = load_scenario("paper").replace(duration_s=4.0)
    return params, [simulate(scenario, params, noise_variance=R, seed=s) for s in SEEDS]


def _mean_ise(sims, config: EstimatorConfig) -> float:
    params, runs = sims
    total = 0.0
    for sim in runs:
        total += run_estimator(make_estimator(config, params), sim).score(sim).ise_theta
    return total / len(runs)


def test_the_table_gives_smaller_gains_for_more_noise() -> None:
    table = load_ki_table(config_path("ki_table.yaml"))
    assert table.k_i_for(1.0) < table.k_i_for(0.1) < table.k_i_for(0.01)


def test_pi_ekf_with_the_tuned_gain_beats_the_passivity_observer(sims) -> None:
    pi_ekf = _mean_ise(sims, EstimatorConfig(PI_EKF, noise_variance=R))  # K_I from table
    passivity = _mean_ise(sims, EstimatorConfig(EstimatorKind.PASSIVITY, noise_variance=R))
    assert pi_ekf < passivity


def test_k_i_tuned_for_r_0_01_is_worse_at_r_0_1_than_k_i_tuned_for_0_1(sims) -> None:
    table = load_ki_table(config_path("ki_table.yaml"))
    right = _mean_ise(sims, EstimatorConfig(PI_EKF, R, pi_ekf=PiEkfGains(K_I=table.k_i_for(R))))
    too_big = _mean_ise(
        sims, EstimatorConfig(PI_EKF, R, pi_ekf=PiEkfGains(K_I=table.k_i_for(0.01)))
    )
    assert too_big > right
