"""Scenario files: every one loads and simulates; profiles mean what the YAML says; bad files fail
with errors that name the file, the key and the problem."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
import yaml

from roadest_can.errors import ConfigError
from roadest_can.physics.params import load_vehicle_params
from roadest_can.physics.scenario import Change, Profile, Sine, load_scenario
from roadest_can.physics.simulator import simulate
from roadest_can.resources import data_path

P = load_vehicle_params()
SCENARIO_DIR = data_path("configs/scenarios")
#: the one-wheel scenarios (``kind: car`` ones are the four-wheel simulator's: tests/carsim)
ALL_SCENARIOS = sorted(
    path.stem
    for path in SCENARIO_DIR.glob("*.yaml")
    if (yaml.safe_load(path.read_text()) or {}).get("kind") != "car"
)

GOOD = """\
description: test
duration_s: 1.0
noise_variance: 0.1
seed: 3
v0_m_s: 10.0
theta: {start: 1.0, changes: [{at_s: 0.5, to: 2.5}]}
torque: {start: -1.0}
"""


def test_the_required_scenarios_exist() -> None:
    required = {"paper", "paper_traction", "ice_patch", "brake_to_standstill"}
    assert required <= set(ALL_SCENARIOS)


@pytest.mark.parametrize("name", ALL_SCENARIOS)
def test_every_scenario_loads_and_simulates(name: str) -> None:
    sc = load_scenario(name)
    assert sc.name == name and sc.description
    sim = simulate(sc, P)
    n = sc.n_samples
    assert sim.t_s.shape == (n,) and sim.x.shape == (n, 3) and sim.y.shape == (n,)
    assert sim.u.shape == sim.theta.shape == sim.slip.shape == sim.force_n.shape == (n,)
    np.testing.assert_array_equal(sim.t_s, np.arange(n) / sc.rate_hz)
    assert sim.t_s[-1] == pytest.approx(sc.duration_s)
    assert np.isfinite(sim.x).all() and np.isfinite(sim.y).all()
    np.testing.assert_array_equal(sim.x[0], sc.initial_state(P))
    assert sim.u[5] == sc.torque_at(sim.t_s[5]) and sim.theta[-1] == sc.theta_at(sim.t_s[-1])
    if sim.u.max() <= 0.0:
        assert sim.x[:, 1].min() >= 0.0  # a brake never turns the wheel backwards


def test_measurement_noise_is_seeded_with_variance_r() -> None:
    sc = load_scenario("paper_100hz")
    a, b = simulate(sc, P), simulate(sc, P)
    np.testing.assert_array_equal(a.y, b.y)
    noise = a.y - a.x[:, 1]
    assert noise.var() == pytest.approx(sc.noise_variance, rel=0.15)  # 1201 samples
    c = simulate(sc, P, seed=sc.seed + 1)
    assert not np.array_equal(c.y, a.y)
    np.testing.assert_array_equal(simulate(sc, P, noise_variance=0.0).y, a.x[:, 1])


def test_overrides_change_rate_and_sample_count() -> None:
    sim = simulate(load_scenario("paper"), P, rate_hz=100.0, noise_variance=0.0)
    assert sim.t_s.shape == (1201,) and sim.scenario.rate_hz == 100.0
    assert sim.scenario.noise_variance == 0.0


def test_paper_theta_profile() -> None:
    sc = load_scenario("paper")
    assert sc.theta_at(0.0) == sc.theta_at(1.999) == 1.0
    assert sc.theta_at(2.0) == sc.theta_at(4.0) == 1.25  # the step takes effect at t = 2 s
    assert sc.theta_at(6.5) == pytest.approx((1.25 + 1.6667) / 2.0)  # cosine midpoint
    assert 1.25 < sc.theta_at(4.5) < 1.25 + (1.6667 - 1.25) * 0.1  # zero slope at the start
    assert sc.theta_at(9.0) == sc.theta_at(12.0) == pytest.approx(1.6667)
    assert sc.duration_s == 12.0 and sc.rate_hz == 1000.0


def test_paper_torque_keeps_the_slip_away_from_zero_without_locking() -> None:
    """The YAML's justification, measured: after the first 1.5 s |slip| > 3 % on every surface,
    more on slippier roads, and the wheel never locks."""
    sim = simulate(load_scenario("paper"), P, noise_variance=0.0)
    assert not sim.locked.any()
    assert sim.u[1:].max() < 0.0 and sim.u.min() >= -2.0  # u[0] = 0: the ramp-in starts
    slip = -sim.slip
    assert slip[sim.t_s >= 1.5].min() > 0.03
    dry, wet, snow = (sim.t_s > 1.5) & (sim.t_s < 2), (sim.t_s > 3.5) & (sim.t_s < 4), sim.t_s > 9.5
    assert slip[dry].mean() < slip[wet].mean() < slip[snow].mean() < 0.12
    assert sim.x[-1, 0] > 15.0  # 12 s of braking does not stop the car


def test_traction_and_ice_patch_scenarios_do_what_they_say() -> None:
    traction = simulate(load_scenario("paper_traction"), P, noise_variance=0.0)
    assert traction.u.min() >= 0.0 and traction.slip[traction.t_s > 1.5].min() > 0.03
    assert traction.slip.max() < 0.12 and traction.x[-1, 0] > traction.x[0, 0]  # no wheel spin
    ice = load_scenario("ice_patch")
    assert [ice.theta_at(t) for t in (2.9, 3.0, 5.9, 6.0)] == [1.0, 2.5, 2.5, 1.0]
    sim = simulate(ice, P, noise_variance=0.0)
    assert not sim.locked.any()
    on_ice = (sim.t_s > 4.5) & (sim.t_s < 6.0)
    assert -sim.slip[on_ice].min() > 0.04


def test_coast_has_almost_no_slip() -> None:
    sim = simulate(load_scenario("coast"), P, noise_variance=0.0)
    assert np.abs(sim.slip).max() < 3e-3  # only the bearing drag sigma_omega*omega brakes


def test_profile_shapes_and_sine() -> None:
    linear = Profile(0.0, (Change(1.0, 2.0, 2.0, "linear"),))
    assert [linear.value_at(t) for t in (0.99, 1.0, 2.0, 3.0, 9.0)] == [0.0, 0.0, 1.0, 2.0, 2.0]
    smooth = Profile(0.0, (Change(1.0, 2.0, 2.0, "smooth"),))
    assert smooth.value_at(1.5) == pytest.approx(1.0 - math.cos(math.pi / 4))
    sine = Profile(1.0, sine=Sine(0.5, 2.0, phase_deg=90.0, from_s=1.0, until_s=2.0))
    assert sine.value_at(0.99) == 1.0 and sine.value_at(2.0) == 1.0
    assert sine.value_at(1.0) == pytest.approx(1.5) and sine.value_at(1.25) == pytest.approx(0.5)
    assert Profile(1.0, (Change(0.0, 2.0),), Sine(0.3, 1.0)).bounds() == (0.7, 2.3)


def test_replace_validates() -> None:
    sc = load_scenario("paper")
    assert sc.replace(noise_variance=0.01, seed=5).noise_variance == 0.01
    with pytest.raises(ConfigError, match="noise_variance: must be >= 0"):
        sc.replace(noise_variance=-1.0)
    with pytest.raises(ConfigError, match="rate: unknown scenario field"):
        sc.replace(rate=100.0)


def _write(tmp_path: Path, text: str) -> Path:
    path = tmp_path / "bad.yaml"
    path.write_text(text)
    return path


@pytest.mark.parametrize(
    ("edit", "key", "problem"),
    [
        (("duration_s: 1.0", "duration_s: -1.0"), "duration_s", "must be > 0"),
        (("duration_s: 1.0", "duration_s: one"), "duration_s", "expected a number"),
        (("seed: 3", "seed: 1.5"), "seed", "expected an integer"),
        (("seed: 3\n", ""), "seed", "missing"),
        (("v0_m_s: 10.0", "v0_m_s: 10.0\nv0: 3"), "v0", "unknown key"),
        (("start: -1.0", "start: -1.0, sine: {amplitude: 1}"), "torque.sine", "frequency_hz"),
        (("to: 2.5}", "to: 2.5, shape: cosine}"), "theta.changes[0].shape", "not one of"),
        (("to: 2.5}", "to: 2.5, over_s: 1, shape: step}"), "theta.changes[0].shape", "over_s"),
        (
            ("to: 2.5}]", "to: 2.5, over_s: 1}, {at_s: 1.0, to: 1}]"),
            "theta.changes[1].at_s",
            "before the previous change ends",
        ),
        (
            ("start: 1.0,", "start: 1.0, sine: {amplitude: 2, frequency_hz: 1},"),
            "theta",
            "must stay > 0",
        ),
    ],
)
def test_validation_errors_name_file_key_and_problem(
    tmp_path: Path, edit: tuple[str, str], key: str, problem: str
) -> None:
    assert edit[0] in GOOD
    path = _write(tmp_path, GOOD.replace(edit[0], edit[1]))
    with pytest.raises(ConfigError) as info:
        load_scenario(path)
    assert info.value.source == str(path)
    assert info.value.item == key
    assert problem in info.value.problem


def test_the_good_file_loads(tmp_path: Path) -> None:
    sc = load_scenario(_write(tmp_path, GOOD))
    assert sc.name == "bad" and sc.theta_at(0.5) == 2.5 and sc.rate_hz == 1000.0


def test_malformed_and_missing_files(tmp_path: Path) -> None:
    with pytest.raises(ConfigError, match="bad.yaml: line 2: invalid YAML"):
        load_scenario(_write(tmp_path, "duration_s: [1.0\n"))
    with pytest.raises(ConfigError, match="<top level>"):
        load_scenario(_write(tmp_path, "- 1\n- 2\n"))
    with pytest.raises(ConfigError, match="no_such_scenario.yaml: file: not found"):
        load_scenario("no_such_scenario")
