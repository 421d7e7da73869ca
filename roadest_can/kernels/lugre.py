"""The one-wheel LuGre model, written once: ``f(x, u, theta)`` with its analytic Jacobians.

State ``x = (v, omega, z)``: vehicle speed [m/s], wheel angular speed [rad/s], bristle deflection
[m]; ``u``: wheel torque [N m] (negative brakes); ``theta``: road condition (1 dry ... 2.5 ice).
The equations, their smoothing and their source are in :mod:`roadest_can.physics.lugre`; this
module is the one place they are computed, for the plant (:mod:`roadest_can.physics.simulator`,
:mod:`roadest_can.carsim.plant`), the estimators and the tests alike.

:func:`linearise` evaluates ``f``, ``df/dx`` and ``df/dtheta`` from the same intermediate values
(there is no second copy of the right-hand side to drift from the first); :func:`derivatives` is
its ``f``. The parameter products are bound once in :class:`LugreConstants`, in the order the
written-out formulas form them, so every result is bit-identical whether this module runs
compiled or interpreted.
"""

from __future__ import annotations

import math

from roadest_can.physics.params import VehicleParams

Vec3 = tuple[float, float, float]
Mat3 = tuple[Vec3, Vec3, Vec3]


class LugreConstants:
    """The parameter products of :func:`linearise`, bound once per :class:`VehicleParams`
    (the model's caller keeps one: looking the parameters up is a large part of the hot path).
    Each is the product the formula forms first, in the same order (no reciprocals: ``x / m``
    is not ``x * (1/m)``)."""

    def __init__(self, p: VehicleParams) -> None:
        self.r = p.r  #: m, wheel radius
        self.ev2 = p.abs_eps_m_s * p.abs_eps_m_s  #: (m/s)^2, smoothing of |v_r|, squared
        self.ew2 = p.abs_eps_rad_s * p.abs_eps_rad_s  #: (rad/s)^2, smoothing of |omega|, squared
        self.v_s = p.v_s  #: m/s, Stribeck velocity
        self.mu_c = p.mu_c
        self.dmu = p.mu_s - p.mu_c
        self.s0 = p.sigma0  #: 1/m
        self.s1 = p.sigma1  #: s/m
        self.kr = p.kappa * p.r
        self.L = p.L  #: m
        self.fn = p.Fn  #: N
        self.fn_s1 = p.Fn * p.sigma1
        self.fn_s2 = p.Fn * p.sigma2
        self.fn_s2_r = p.Fn * p.sigma2 * p.r
        self.m = p.m  #: kg
        self.j = p.J  #: kg m^2
        self.sw = p.sigma_omega  #: N m s/rad
        self.s2_wheel = p.sigma2_in_wheel_row


class Linearisation:
    """``f`` and its Jacobians at one point: ``f0..f2`` = (v', omega', z'), ``aij`` =
    ``d f_i / d x_j`` with ``x = (v, omega, z)``, ``g0..g2`` = ``d f_i / d theta``; the tyre
    force ``force_n`` [N] and the force on the wheel ``wheel_force_n`` [N] (``force_n``, or
    without the viscous term when ``sigma2_in_wheel_row`` is false)."""

    def __init__(
        self,
        f0: float,
        f1: float,
        f2: float,
        a00: float,
        a01: float,
        a02: float,
        a10: float,
        a11: float,
        a12: float,
        a20: float,
        a21: float,
        a22: float,
        g0: float,
        g1: float,
        g2: float,
        force_n: float,
        wheel_force_n: float,
    ) -> None:
        self.f0, self.f1, self.f2 = f0, f1, f2
        self.a00, self.a01, self.a02 = a00, a01, a02
        self.a10, self.a11, self.a12 = a10, a11, a12
        self.a20, self.a21, self.a22 = a20, a21, a22
        self.g0, self.g1, self.g2 = g0, g1, g2
        self.force_n = force_n
        self.wheel_force_n = wheel_force_n

    @property
    def f(self) -> Vec3:
        """(v', omega', z')."""
        return (self.f0, self.f1, self.f2)

    @property
    def dfdx(self) -> Mat3:
        """Rows ``d f_i / d (v, omega, z)``."""
        return (
            (self.a00, self.a01, self.a02),
            (self.a10, self.a11, self.a12),
            (self.a20, self.a21, self.a22),
        )

    @property
    def dfdtheta(self) -> Vec3:
        return (self.g0, self.g1, self.g2)


def linearise(
    v: float, omega: float, z: float, u: float, theta: float, k: LugreConstants
) -> Linearisation:
    """``f(x, u, theta)``, ``df/dx`` and ``df/dtheta`` (eq. (3)-(7), smoothed |.|)."""
    vr = k.r * omega - v  # slip speed
    a = math.sqrt(vr * vr + k.ev2)  # smoothed |v_r|
    da = vr / a  # d|v_r|/dv_r
    w = math.sqrt(omega * omega + k.ew2)  # smoothed |omega|
    dw = omega / w  # d|omega|/domega
    s = math.sqrt(a / k.v_s)
    e = k.dmu * math.exp(-s)
    g = k.mu_c + e  # Stribeck curve, eq. (5)
    dg = -e * da / (2.0 * k.v_s * s)  # dg/dv_r
    ratio = a / g
    dratio = (da * g - a * dg) / (g * g)  # d(|v_r|/g)/dv_r
    theta_s0 = theta * k.s0
    c = theta_s0 * ratio + k.kr * w / k.L
    zdot = vr - c * z  # eq. (6)
    # partial derivatives of z' with respect to v_r, omega (beyond v_r), z and theta
    dzd_vr = 1.0 - theta_s0 * dratio * z
    dzd_w = -k.kr * dw * z / k.L
    dzd_z = -c
    dzd_theta = -k.s0 * ratio * z
    dz_dv = -dzd_vr
    dz_domega = k.r * dzd_vr + dzd_w
    # tyre force, eq. (3), and its derivatives
    f_bristle = k.fn * (k.s0 * z + k.s1 * zdot)
    force = f_bristle + k.fn_s2 * vr
    db_dv, db_dw, db_dz = k.fn_s1 * dz_dv, k.fn_s1 * dz_domega, k.fn * (k.s0 + k.s1 * dzd_z)
    df_dv, df_dw = db_dv - k.fn_s2, db_dw + k.fn_s2_r
    df_dtheta = k.fn_s1 * dzd_theta
    if k.s2_wheel:
        wheel_force, dw_dv, dw_dw = force, df_dv, df_dw
    else:
        wheel_force, dw_dv, dw_dw = f_bristle, db_dv, db_dw
    m, j, neg_r = k.m, k.j, -k.r
    return Linearisation(
        force / m,
        (u - k.r * wheel_force - k.sw * omega) / j,
        zdot,
        df_dv / m,
        df_dw / m,
        db_dz / m,
        neg_r * dw_dv / j,
        (neg_r * dw_dw - k.sw) / j,
        neg_r * db_dz / j,
        dz_dv,
        dz_domega,
        dzd_z,
        df_dtheta / m,
        neg_r * df_dtheta / j,
        dzd_theta,
        force,
        wheel_force,
    )


def derivatives(
    v: float, omega: float, z: float, u: float, theta: float, k: LugreConstants
) -> Vec3:
    """``f(x, u, theta)``: (v', omega', z'), as :func:`linearise` computes it."""
    lin = linearise(v, omega, z, u, theta, k)
    return (lin.f0, lin.f1, lin.f2)
