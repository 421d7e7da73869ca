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

The model is computed in one place, :mod:`roadest_can.kernels.lugre` (compiled, bound to a
:class:`~roadest_can.kernels.lugre.LugreConstants` once per parameter set); the functions here
take a :class:`VehicleParams` and are for callers off the hot path (tests, tooling, the plant's
occasional force read-out).
"""

from __future__ import annotations

import math

from roadest_can.kernels import lugre as kernel
from roadest_can.kernels.lugre import Linearisation, LugreConstants, Mat3, Vec3
from roadest_can.physics.params import VehicleParams

__all__ = [
    "Linearisation",
    "LugreConstants",
    "Mat3",
    "Vec3",
    "derivatives",
    "linearise",
    "slip_speed",
    "steady_state_force",
    "stribeck",
    "tyre_force",
]


def slip_speed(v: float, omega: float, p: VehicleParams) -> float:
    """``v_r = r*omega - v`` [m/s]."""
    return p.r * omega - v


def stribeck(vr: float, p: VehicleParams) -> float:
    """``g(v_r)`` of eq. (5) on the smoothed ``|v_r|``."""
    a = math.sqrt(vr * vr + p.abs_eps_m_s * p.abs_eps_m_s)
    return p.mu_c + (p.mu_s - p.mu_c) * math.exp(-math.sqrt(a / p.v_s))


def linearise(
    v: float, omega: float, z: float, u: float, theta: float, p: VehicleParams
) -> Linearisation:
    """``f`` and its analytic Jacobians ``df/dx`` (3x3) and ``df/dtheta`` (3)."""
    return kernel.linearise(v, omega, z, u, theta, LugreConstants(p))


def derivatives(v: float, omega: float, z: float, u: float, theta: float, p: VehicleParams) -> Vec3:
    """``f(x, u, theta)``: (v', omega', z')."""
    return kernel.derivatives(v, omega, z, u, theta, LugreConstants(p))


def tyre_force(v: float, omega: float, z: float, theta: float, p: VehicleParams) -> float:
    """Tyre force ``F`` of eq. (3) [N]; positive drives the car forward."""
    return kernel.linearise(v, omega, z, 0.0, theta, LugreConstants(p)).force_n


def steady_state_force(vr: float, omega: float, theta: float, p: VehicleParams) -> float:
    """Tyre force once the bristles settle (``z' = 0``) at constant ``v_r``, ``omega`` [N]."""
    a = math.sqrt(vr * vr + p.abs_eps_m_s * p.abs_eps_m_s)
    w = math.sqrt(omega * omega + p.abs_eps_rad_s * p.abs_eps_rad_s)
    c = theta * p.sigma0 * a / stribeck(vr, p) + p.kappa * p.r * w / p.L
    return p.Fn * (p.sigma0 * vr / c + p.sigma2 * vr)
