"""The analytic Jacobians of ``lugre.linearise`` against central finite differences.

The grid covers the places where the bare model has no derivative and the smoothing
``|x| -> sqrt(x^2 + eps^2)`` must carry it: the slip speed v_r below, at and above
``abs_eps_m_s`` on both sides of 0 (a sign change of v_r), omega at, below and above
``abs_eps_rad_s`` (and negative), plus ordinary braking/traction points, for both model forms.

Central differences use a step far below eps (7.5e-9 in v and omega, where eps is 1e-4 m/s
and 1e-3 rad/s) with Richardson extrapolation, so their truncation error is negligible (about
(h/eps)^4); the tolerance is 1e-6 relative per entry plus the rounding error of the quotient.
"""

from __future__ import annotations

import dataclasses
import itertools

import numpy as np
import pytest

from roadest_can.physics import lugre
from roadest_can.physics.params import VehicleParams, load_vehicle_params

P = load_vehicle_params()
EPS_V = P.abs_eps_m_s


def _grid_points() -> list[tuple[float, float, float, float]]:
    """(v, omega, z, theta) points; v_r = r*omega - v is set directly where it matters."""
    points = []
    vr_values = [0.0, 0.3 * EPS_V, EPS_V, 3.0 * EPS_V, 1e-2, 0.5, 3.0]
    vr_values += [-x for x in vr_values if x > 0]
    for v, vr, z, theta in itertools.product(
        (30.0, 2.0), vr_values, (-8e-3, 0.0, 2e-3), (1.0, 2.5)
    ):
        points.append((v, (v + vr) / P.r, z, theta))
    eps_w = P.abs_eps_rad_s
    for omega, v, z in itertools.product(
        (0.0, 0.3 * eps_w, eps_w, 3.0 * eps_w, -eps_w, 1e-1), (0.0, 1e-4, 0.5), (-4e-3, 1e-3)
    ):
        points.append((v, omega, z, 1.6667))
    return points


def _f(x: np.ndarray, u: float, theta: float, p: VehicleParams) -> np.ndarray:
    return np.array(lugre.derivatives(float(x[0]), float(x[1]), float(x[2]), u, theta, p))


def _central(fun, x0: float, h: float) -> np.ndarray:
    """Richardson-extrapolated central difference, O(h^4)."""
    d1 = (fun(x0 + h) - fun(x0 - h)) / (2.0 * h)
    d2 = (fun(x0 + h / 2) - fun(x0 - h / 2)) / h
    return (4.0 * d2 - d1) / 3.0


# Steps far below the smoothing widths (1e-4 m/s, 1e-3 rad/s) and powers of two, so that x +- h
# and the slip speed r*omega - v built from it are exact in floating point (r = 0.25 is one too):
# only the rounding of f itself is left in the quotient.
STEPS = (2.0**-27, 2.0**-27, 2.0**-30)  # m/s, rad/s, m (7.5e-9, 7.5e-9, 9.3e-10)
THETA_STEP = 2.0**-13  # f is linear in theta, so only rounding limits this one


def _numeric_jacobians(x: np.ndarray, u: float, theta: float, p: VehicleParams):
    dfdx = np.empty((3, 3))
    for j in range(3):

        def along(value: float, j: int = j) -> np.ndarray:
            xj = x.astype(float).copy()
            xj[j] = value
            return _f(xj, u, theta, p)

        dfdx[:, j] = _central(along, float(x[j]), STEPS[j])
    dfdtheta = _central(lambda th: _f(x, u, th, p), theta, THETA_STEP)
    return dfdx, dfdtheta


def _assert_close(
    analytic: np.ndarray, numeric: np.ndarray, f: np.ndarray, steps: np.ndarray, where: str
) -> None:
    """Entry-wise: 1e-6 relative plus the rounding error of the difference quotient.

    Rounding: each f_i carries about 1e-15 of its terms (bounded by 10*max(|f_i|, 1)), divided
    by the step of column j.
    """
    rounding = 1e-14 * np.maximum(np.abs(f), 1.0)[:, None] / steps[None, :]
    tol = 1e-6 * np.abs(numeric) + rounding
    bad = np.abs(analytic - numeric) > tol
    assert not bad.any(), f"{where}: analytic\n{analytic}\nnumeric\n{numeric}\nbad\n{bad}"


@pytest.mark.parametrize("in_wheel_row", [True, False], ids=["consistent-F", "eq7-literal"])
def test_jacobians_match_central_differences_on_the_grid(in_wheel_row: bool) -> None:
    p = dataclasses.replace(P, sigma2_in_wheel_row=in_wheel_row)
    u = -1.5
    for v, omega, z, theta in _grid_points():
        x = np.array([v, omega, z], dtype=float)
        lin = lugre.linearise(v, omega, z, u, theta, p)
        dfdx, dfdtheta = _numeric_jacobians(x, u, theta, p)
        where = f"v={v} omega={omega} z={z} theta={theta} v_r={p.r * omega - v:.3g}"
        np.testing.assert_allclose(lin.f, _f(x, u, theta, p), rtol=1e-14, atol=1e-14)
        f = np.array(lin.f)
        _assert_close(np.array(lin.dfdx), dfdx, f, np.array(STEPS), where + " df/dx")
        _assert_close(
            np.array(lin.dfdtheta)[:, None],
            dfdtheta[:, None],
            f,
            np.array([THETA_STEP]),
            where + " df/dtheta",
        )


def test_jacobian_is_continuous_through_vr_zero() -> None:
    """The smoothing makes df/dv continuous across v_r = 0: no jump between -eps/10 and +eps/10."""
    v, z, theta = 20.0, -3e-3, 1.25
    rows = [
        np.array(lugre.linearise(v, (v + vr) / P.r, z, -1.0, theta, P).dfdx)
        for vr in (-0.1 * EPS_V, 0.0, 0.1 * EPS_V)
    ]
    scale = np.abs(rows[1]).max()
    assert np.abs(rows[0] - rows[2]).max() < 0.05 * scale


def test_the_check_catches_a_wrong_jacobian() -> None:
    """The comparison is strict enough to see a 1e-4 error in one entry (so it can fail)."""
    v, omega, z, theta = 30.0, 29.0 / P.r, -8e-3, 1.0
    lin = lugre.linearise(v, omega, z, -1.5, theta, P)
    dfdx, _ = _numeric_jacobians(np.array([v, omega, z]), -1.5, theta, P)
    wrong = np.array(lin.dfdx)
    wrong[2, 0] *= 1.0 + 1e-4
    _assert_close(np.array(lin.dfdx), dfdx, np.array(lin.f), np.array(STEPS), "exact")
    with pytest.raises(AssertionError):
        _assert_close(wrong, dfdx, np.array(lin.f), np.array(STEPS), "perturbed")
