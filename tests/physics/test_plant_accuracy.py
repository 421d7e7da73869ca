"""The plant against scipy's LSODA at rtol 1e-9, atol 1e-12 on the paper scenario.

Both integrate the same thing: interval by interval, with the torque and theta that
``simulate`` applied over ``[t_k, t_k+1]`` (zero-order hold), from the state at ``t_k``.
LSODA integrates ``lugre.derivatives`` (the bare model; the paper scenario never locks the wheel,
which the test checks first, so the brake model is inactive). The error of state i is
``max_k |x_plant[k, i] - x_lsoda[k, i]| / max_k |x_lsoda[k, i]|``: relative to the scale that
state takes in the run (z crosses 0, so a pointwise relative error would be meaningless).
"""

from __future__ import annotations

import numpy as np
import pytest

from roadest_can.physics import lugre
from roadest_can.physics.params import load_vehicle_params
from roadest_can.physics.scenario import load_scenario
from roadest_can.physics.simulator import simulate

scipy_integrate = pytest.importorskip("scipy.integrate")

P = load_vehicle_params()


def _lsoda_reference(sim) -> np.ndarray:
    x = np.array(sim.x[0], dtype=float)
    out = [x]
    for k in range(len(sim.t_s) - 1):
        u, theta = float(sim.u[k]), float(sim.theta[k])
        sol = scipy_integrate.solve_ivp(
            lambda _t, s, u=u, theta=theta: lugre.derivatives(s[0], s[1], s[2], u, theta, P),
            (float(sim.t_s[k]), float(sim.t_s[k + 1])),
            x,
            method="LSODA",
            rtol=1e-9,
            atol=1e-12,
        )
        assert sol.success, sol.message
        x = sol.y[:, -1]
        out.append(x)
    return np.array(out)


def _scaled_error(x: np.ndarray, reference: np.ndarray) -> np.ndarray:
    return np.abs(x - reference).max(axis=0) / np.abs(reference).max(axis=0)


@pytest.mark.parametrize("name", ["paper", "paper_100hz"])
def test_plant_matches_lsoda_to_1e6_of_each_state_scale(name: str) -> None:
    sim = simulate(load_scenario(name), P, noise_variance=0.0)
    assert not sim.locked.any() and sim.x[:, 1].min() > 0.0  # the brake model stays inactive
    error = _scaled_error(sim.x, _lsoda_reference(sim))
    assert error.max() < 1e-6, f"v, omega, z errors relative to their scale: {error}"


def test_the_comparison_sees_a_coarse_integrator() -> None:
    """The same check fails for 5 ms substeps on the 100 Hz scenario: it can fail."""
    sc = load_scenario("paper_100hz")
    fine = simulate(sc, P, noise_variance=0.0)
    coarse = simulate(sc, P, noise_variance=0.0, max_substep_s=5e-3)
    assert _scaled_error(coarse.x, fine.x).max() > 1e-6
