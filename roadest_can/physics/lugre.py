"""The one-wheel LuGre model with Deur's kappa term, eq. (3)-(7) of Matusko et al. (2003).

State ``x = (v, omega, z)``: vehicle speed [m/s], wheel angular speed [rad/s], bristle deflection
[m]; input ``u``: wheel torque [N m] (negative brakes); ``theta``: road condition
(1 dry ... 2.5 ice).

    v_r   = r*omega - v                                  relative (slip) speed, < 0 when braking
    g     = mu_c + (mu_s - mu_c) * exp(-sqrt(|v_r| / v_s))                               (5)
    c     = theta*sigma0*|v_r|/g + kappa*r*|omega|/L
    z'    = v_r - c*z                                                                    (6)
    F     = Fn*(sigma0*z + sigma1*z' + sigma2*v_r)                                       (3)
    v'    = F/m
    omega'= (u - r*F_w - sigma_omega*omega)/J

``F_w`` is ``F`` (the consistent physics: the same tyre force acts on car and wheel), or ``F``
without the ``sigma2*v_r`` term when ``sigma2_in_wheel_row`` is false (eq. (7) literally).

**Smoothing.** ``|v_r|``, ``sqrt(|v_r/v_s|)`` and ``|omega|`` have no derivative at zero. Every
``|x|`` is replaced by ``sqrt(x^2 + eps^2)`` (``eps`` = ``abs_eps_m_s`` for ``v_r``,
``abs_eps_rad_s`` for ``omega``): smooth everywhere, equal to ``|x|`` within ``eps`` and with a
slope that goes continuously from -1 to 1 over a band of a few ``eps`` around zero. ``sqrt`` of the
smoothed value is then smooth as well, because its argument never reaches 0 (it is at least
``eps``). Plant and estimators use the same ``f`` so the smoothing is not a model error.

Everything here is scalar Python float arithmetic: on 3-element states it is several times faster
than numpy, and it is the estimator's hot path.
"""

from __future__ import annotations

import math
from typing import NamedTuple

from roadest_can.physics.params import VehicleParams

Vec3 = tuple[float, float, float]
Mat3 = tuple[Vec3, Vec3, Vec3]


class Linearisation(NamedTuple):
    """``f`` with its analytic Jacobians at one point."""

    f: Vec3  #: (v', omega', z')
    dfdx: Mat3  #: rows d f_i / d (v, omega, z)
    dfdtheta: Vec3  #: d f_i / d theta
    force_n: float  #: tyre force F [N]


def slip_speed(v: float, omega: float, p: VehicleParams) -> float:
    """``v_r = r*omega - v`` [m/s]."""
    return p.r * omega - v


def stribeck(vr: float, p: VehicleParams) -> float:
    """``g(v_r)`` of eq. (5) on the smoothed ``|v_r|``."""
    a = math.sqrt(vr * vr + p.abs_eps_m_s * p.abs_eps_m_s)
    return p.mu_c + (p.mu_s - p.mu_c) * math.exp(-math.sqrt(a / p.v_s))


def derivatives(v: float, omega: float, z: float, u: float, theta: float, p: VehicleParams) -> Vec3:
    """``f(x, u, theta)``: (v', omega', z')."""
    vr = p.r * omega - v
    a = math.sqrt(vr * vr + p.abs_eps_m_s * p.abs_eps_m_s)
    w = math.sqrt(omega * omega + p.abs_eps_rad_s * p.abs_eps_rad_s)
    g = p.mu_c + (p.mu_s - p.mu_c) * math.exp(-math.sqrt(a / p.v_s))
    c = theta * p.sigma0 * a / g + p.kappa * p.r * w / p.L
    zdot = vr - c * z
    f_bristle = p.Fn * (p.sigma0 * z + p.sigma1 * zdot)
    f_viscous = p.Fn * p.sigma2 * vr
    force = f_bristle + f_viscous
    wheel_force = force if p.sigma2_in_wheel_row else f_bristle
    return (force / p.m, (u - p.r * wheel_force - p.sigma_omega * omega) / p.J, zdot)


def tyre_force(v: float, omega: float, z: float, theta: float, p: VehicleParams) -> float:
    """Tyre force ``F`` of eq. (3) [N]; positive drives the car forward."""
    return derivatives(v, omega, z, 0.0, theta, p)[0] * p.m


class LugreConstants:
    """The parameter products :func:`linearise_flat` needs, bound once (attribute lookups on
    :class:`VehicleParams` are a large part of the hot path). Each is the product the written-out
    formula of :func:`linearise` forms first, in the same order, so the results are bit-identical
    (no reciprocals: ``x / m`` is not ``x * (1/m)``)."""

    __slots__ = (
        "r", "neg_r", "ev2", "ew2", "v_s", "two_v_s", "mu_c", "dmu", "s0", "neg_s0", "s1",
        "kr", "neg_kr", "L", "fn", "fn_s1", "fn_s2", "fn_s2_r", "m", "j", "sw", "s2_wheel",
    )  # fmt: skip

    def __init__(self, p: VehicleParams) -> None:
        self.r = p.r
        self.neg_r = -p.r
        self.ev2 = p.abs_eps_m_s * p.abs_eps_m_s
        self.ew2 = p.abs_eps_rad_s * p.abs_eps_rad_s
        self.v_s = p.v_s
        self.two_v_s = 2.0 * p.v_s
        self.mu_c = p.mu_c
        self.dmu = p.mu_s - p.mu_c
        self.s0 = p.sigma0
        self.neg_s0 = -p.sigma0
        self.s1 = p.sigma1
        self.kr = p.kappa * p.r
        self.neg_kr = -p.kappa * p.r
        self.L = p.L
        self.fn = p.Fn
        self.fn_s1 = p.Fn * p.sigma1
        self.fn_s2 = p.Fn * p.sigma2
        self.fn_s2_r = p.Fn * p.sigma2 * p.r
        self.m = p.m
        self.j = p.J
        self.sw = p.sigma_omega
        self.s2_wheel = p.sigma2_in_wheel_row


#: id(params) -> (params, constants); holding ``params`` keeps its id from being reused
_CONSTANTS: dict[int, tuple[VehicleParams, LugreConstants]] = {}


def constants(p: VehicleParams) -> LugreConstants:
    """The :class:`LugreConstants` of ``p``, built once per parameter object."""
    entry = _CONSTANTS.get(id(p))
    if entry is not None and entry[0] is p:
        return entry[1]
    if len(_CONSTANTS) >= 32:  # bounded: tests and tuning build many parameter sets
        _CONSTANTS.clear()
    k = LugreConstants(p)
    _CONSTANTS[id(p)] = (p, k)
    return k


#: (f0, f1, f2, a00, a01, a02, a10, a11, a12, a20, a21, a22, g0, g1, g2, force_n)
Flat16 = tuple[
    float, float, float, float, float, float, float, float,
    float, float, float, float, float, float, float, float,
]  # fmt: skip


def linearise_flat(
    v: float, omega: float, z: float, u: float, theta: float, k: LugreConstants
) -> Flat16:
    """:func:`linearise` as one flat tuple ``(f, df/dx by rows, df/dtheta, F)`` (the hot path)."""
    vr = k.r * omega - v
    a = math.sqrt(vr * vr + k.ev2)
    da = vr / a  # d|v_r|/dv_r
    w = math.sqrt(omega * omega + k.ew2)
    dw = omega / w  # d|omega|/domega
    s = math.sqrt(a / k.v_s)
    e = k.dmu * math.exp(-s)
    g = k.mu_c + e
    dg = -e * da / (k.two_v_s * s)  # dg/dv_r
    ratio = a / g
    dratio = (da * g - a * dg) / (g * g)  # d(|v_r|/g)/dv_r
    theta_s0 = theta * k.s0
    L = k.L
    c = theta_s0 * ratio + k.kr * w / L
    zdot = vr - c * z
    # partial derivatives of z' with respect to v_r, omega (beyond v_r), z and theta
    dzd_vr = 1.0 - theta_s0 * dratio * z
    dzd_w = k.neg_kr * dw * z / L
    dzd_z = -c
    dzd_theta = k.neg_s0 * ratio * z
    dz_dv = -dzd_vr
    dz_domega = k.r * dzd_vr + dzd_w

    fn, fn_s1 = k.fn, k.fn_s1
    f_bristle = fn * (k.s0 * z + k.s1 * zdot)
    force = f_bristle + k.fn_s2 * vr
    # dF/d(v, omega, z) and dF/dtheta
    db_dv, db_dw, db_dz = fn_s1 * dz_dv, fn_s1 * dz_domega, fn * (k.s0 + k.s1 * dzd_z)
    df_dv, df_dw = db_dv - k.fn_s2, db_dw + k.fn_s2_r
    df_dtheta = fn_s1 * dzd_theta
    if k.s2_wheel:
        wheel_force, dw_dv, dw_dw = force, df_dv, df_dw
    else:
        wheel_force, dw_dv, dw_dw = f_bristle, db_dv, db_dw
    m, j, neg_r = k.m, k.j, k.neg_r
    return (
        force / m, (u - k.r * wheel_force - k.sw * omega) / j, zdot,
        df_dv / m, df_dw / m, db_dz / m,
        neg_r * dw_dv / j, (neg_r * dw_dw - k.sw) / j, neg_r * db_dz / j,
        dz_dv, dz_domega, dzd_z,
        df_dtheta / m, neg_r * df_dtheta / j, dzd_theta,
        force,
    )  # fmt: skip


def linearise(
    v: float, omega: float, z: float, u: float, theta: float, p: VehicleParams
) -> Linearisation:
    """``f`` and its analytic Jacobians ``df/dx`` (3x3) and ``df/dtheta`` (3)."""
    f0, f1, f2, a00, a01, a02, a10, a11, a12, a20, a21, a22, g0, g1, g2, force = linearise_flat(
        v, omega, z, u, theta, constants(p)
    )
    return Linearisation(
        (f0, f1, f2), ((a00, a01, a02), (a10, a11, a12), (a20, a21, a22)), (g0, g1, g2), force
    )


def steady_state_force(vr: float, omega: float, theta: float, p: VehicleParams) -> float:
    """Tyre force once the bristles settle (``z' = 0``) at constant ``v_r``, ``omega`` [N]."""
    a = math.sqrt(vr * vr + p.abs_eps_m_s * p.abs_eps_m_s)
    w = math.sqrt(omega * omega + p.abs_eps_rad_s * p.abs_eps_rad_s)
    c = theta * p.sigma0 * a / stribeck(vr, p) + p.kappa * p.r * w / p.L
    return p.Fn * (p.sigma0 * vr / c + p.sigma2 * vr)
