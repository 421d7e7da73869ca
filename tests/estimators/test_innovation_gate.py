"""The chi-square gate of the one-wheel EKFs and their filterpy-style diagnostics."""

from __future__ import annotations

import math

import numpy as np
import pytest

from roadest_can.estimators.config import EstimatorConfig, make_estimator
from roadest_can.estimators.innovation import InnovationGate
from roadest_can.physics.params import load_vehicle_params
from roadest_can.physics.scenario import load_scenario
from roadest_can.physics.simulator import simulate

P = load_vehicle_params()
KINDS = ("pi_ekf", "change_ekf")


def _run(kind: str, spike_at: int | None, spike_rad_s: float = 3.0, n: int = 3000, drop=None):
    """The first ``n`` samples of the paper's braking run, one omega spiked by ``spike_rad_s``
    (or the sample ``drop`` left out: predicted to, never updated with)."""
    sim = simulate(load_scenario("paper").replace(duration_s=n / 1000.0), P, seed=1000)
    est = make_estimator(EstimatorConfig.from_mapping({"kind": kind}), P)
    t, u, y = sim.t_s.tolist(), sim.u.tolist(), sim.y.tolist()
    if spike_at is not None:
        y[spike_at] += spike_rad_s
    est.reset(t[0], y[0])
    thetas = []
    for k in range(1, len(t)):
        est.predict(t[k], u[k - 1])
        if k != drop:
            est.update(t[k], y[k])
        if k == spike_at:
            diag = est.diagnostics()
        thetas.append(est.theta)
    return est, np.array(thetas), diag if spike_at is not None else est.diagnostics()


@pytest.mark.parametrize("kind", KINDS)
def test_an_in_range_spike_is_gated_and_changes_nothing(kind: str) -> None:
    """A 3 rad/s spike (about 9 sigma at R = 0.1) at 2 s: rejected, counted, and the estimate
    is exactly that of the run where that sample never came."""
    clean, theta_clean, _ = _run(kind, None, drop=2000)
    spiked, theta_spiked, diag = _run(kind, 2000)
    assert spiked.gate.rejected == 1 and clean.gate.rejected == 0
    assert diag.gated and diag.nis > 30.0
    assert np.array_equal(diag.x_post, diag.x_prior) and diag.theta_post == diag.theta_prior
    assert np.array_equal(theta_clean, theta_spiked)


@pytest.mark.parametrize("kind", KINDS)
def test_without_the_gate_the_spike_moves_the_estimate(kind: str) -> None:
    """The same spike with the gate off reaches the update (the gate test above is not vacuous)."""
    sim = simulate(load_scenario("paper").replace(duration_s=2.5), P, seed=1000)
    cfg = EstimatorConfig.from_mapping({"kind": kind, "consistency": {"gate_nis": 1e12}})
    est = make_estimator(cfg, P)
    t, u, y = sim.t_s.tolist(), sim.u.tolist(), sim.y.tolist()
    y[2000] += 3.0
    est.reset(t[0], y[0])
    for k in range(1, 2001):
        est.predict(t[k], u[k - 1])
        est.update(t[k], y[k])
    diag = est.diagnostics()
    assert not diag.gated and est.gate.rejected == 0
    assert not np.array_equal(diag.x_post, diag.x_prior)


@pytest.mark.parametrize("kind", KINDS)
def test_diagnostics_are_the_textbook_quantities(kind: str) -> None:
    """innovation = y - omega_prior, S = P_prior[1,1] + R, NIS = e^2/S, posterior = state."""
    est, _, diag = _run(kind, None, n=1500)
    r_used = diag.innovation_variance - diag.P_prior[1, 1]
    if kind == "pi_ekf":
        assert r_used == pytest.approx(est.noise_variance, rel=1e-9)
    else:  # change_ekf re-estimates R after each update: S used the one before
        assert r_used == pytest.approx(est.noise_variance_estimate, rel=1e-2)
    assert diag.nis == pytest.approx(diag.innovation**2 / diag.innovation_variance, rel=1e-12)
    assert np.array_equal(diag.x_post, est.x) and np.allclose(diag.P_post, est.P)
    assert diag.theta_post == est.theta and diag.t_s == est.t_s
    assert diag.log_likelihood == pytest.approx(
        -0.5 * (math.log(2 * math.pi * diag.innovation_variance) + diag.nis)
    )


@pytest.mark.parametrize("kind", KINDS)
def test_the_gate_never_fires_on_the_paper_runs(kind: str) -> None:
    """Correct data, the paper's noise levels: the largest NIS stays well under the gate."""
    for scenario, r in (("paper", 0.1), ("paper", 0.01), ("paper", 1.0), ("paper_traction", 0.1)):
        sim = simulate(load_scenario(scenario).replace(noise_variance=r), P, seed=1000)
        est = make_estimator(EstimatorConfig.from_mapping({"kind": kind, "noise_variance": r}), P)
        t, u, y = sim.t_s.tolist(), sim.u.tolist(), sim.y.tolist()
        est.reset(t[0], y[0])
        for k in range(1, len(t)):
            est.predict(t[k], u[k - 1])
            est.update(t[k], y[k])
        assert est.gate.rejected == 0, (scenario, r)


def test_a_lost_model_is_followed_again_after_max_gated_s() -> None:
    gate = InnovationGate(threshold_nis=30.0, max_gated_s=0.05)
    assert gate.admits(0.0, 1.0)
    assert not gate.admits(0.001, 100.0) and not gate.admits(0.05, 100.0)
    assert gate.admits(0.0515, 100.0)  # gated for longer than 50 ms: take it again
    assert gate.rejected == 2
    assert gate.admits(0.06, 2.0) and not gate.admits(0.07, 100.0)  # a good sample ends the run
