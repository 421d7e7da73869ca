"""Discrete-time propagation of the LuGre wheel model for the EKFs: state, covariance, sensitivity.

The continuous model ``x' = f(x, u, theta)`` (``roadest_can.physics.lugre``) is propagated from one
time to the next with the torque held (zero-order hold) in substeps of at most ``max_substep_s``.
Each substep of length ``h`` linearises once at its start (``A = df/dx``, ``G = df/dtheta``) and
uses the second-order Taylor (exponential-integrator) step

    x   <- x + h f + h^2/2 A f                     (exact to O(h^3) for the autonomous ZOH system)
    Phi  = I + h A + h^2/2 A^2                      (transition matrix of the same order)
    P   <- Phi P Phi^T + Qc h                       (Qc: continuous spectral density, so Q ~ dt)
    W   <- Phi W + (h I + h^2/2 A) G                (W = dx/dtheta, the parameter sensitivity)

Stability: ``1 + h lam + (h lam)^2/2`` has modulus < 1 for real ``h lam`` in (-2, 0). The LuGre
bristle mode is the stiff one (about -100 .. -1000 1/s), so each substep is additionally shortened
to ``h <= 1/max|A_ii|``: a 10 ms measurement interval (100 Hz) becomes ten or more substeps and the
filter stays stable at any measurement rate.

**Brake lock.** The model has no Coulomb brake: a brake torque (``u < 0``) would drive ``omega``
below zero once the wheel stops, whereas the real brake holds it (see
``roadest_can.physics.simulator``). So while ``u < 0``, ``omega <= 0`` and the model's ``omega'``
is not positive (the brake can hold what the tyre pushes), a substep is *locked*: ``omega'`` and
its row of ``A`` and ``G`` are zero (omega is held at 0 and theta has no effect on it); after any
substep under braking ``omega`` is clamped to ``>= 0``. The returned ``df/dtheta`` of a locked
substep has ``G[1] = 0``, so the PI-EKF sees no sensitivity and holds theta.

Everything is plain float arithmetic on tuples (``P`` as its six upper-triangle entries): on a
3-state model this is several times faster than numpy calls, and it is the estimator's hot path.
"""

from __future__ import annotations

import math

from roadest_can.estimators.base import is_finite
from roadest_can.physics.lugre import constants, linearise_flat
from roadest_can.physics.params import VehicleParams

#: P as (p00, p01, p02, p11, p12, p22)
Sym3 = tuple[float, float, float, float, float, float]
Vec3 = tuple[float, float, float]

#: a substep never makes ``h * |A_ii|`` larger than this (inside the Taylor-2 stability interval)
STIFF_LIMIT = 1.0


def propagate(
    x: Vec3,
    P: Sym3,
    W: Vec3,
    u: float,
    theta: float,
    dt_s: float,
    q_c: Vec3,
    p: VehicleParams,
    max_substep_s: float,
) -> tuple[Vec3, Sym3, Vec3, Vec3]:
    """Propagate ``(x, P, W)`` over ``dt_s`` with torque ``u``; also return the last ``df/dtheta``.

    ``q_c`` is the diagonal of the continuous process-noise spectral density (v, omega, z).
    """
    v, w, z = x
    p00, p01, p02, p11, p12, p22 = P
    s0, s1, s2 = W
    q0, q1, q2 = q_c
    g0 = g1 = g2 = 0.0
    k = constants(p)
    braking = u < 0.0
    remaining = dt_s
    while remaining > 0.0:
        f0, f1, f2, a00, a01, a02, a10, a11, a12, a20, a21, a22, g0, g1, g2, _ = linearise_flat(
            v, w, z, u, theta, k
        )
        if braking and w <= 0.0 and f1 <= 0.0:  # brake lock (module doc)
            w = 0.0
            f1 = g1 = a10 = a11 = a12 = 0.0
        # stiff = max(|a00|, |a11|, |a22|), written out (no builtin call; same result as max)
        stiff = abs(a00)
        if abs(a11) > stiff:
            stiff = abs(a11)
        if abs(a22) > stiff:
            stiff = abs(a22)
        h = remaining if remaining <= max_substep_s else max_substep_s
        if h * stiff > STIFF_LIMIT:
            h = STIFF_LIMIT / stiff
        remaining -= h
        if remaining < 1e-12:
            remaining = 0.0
        hh = 0.5 * h * h
        # state: x + h f + h^2/2 A f
        v += h * f0 + hh * (a00 * f0 + a01 * f1 + a02 * f2)
        w += h * f1 + hh * (a10 * f0 + a11 * f1 + a12 * f2)
        z += h * f2 + hh * (a20 * f0 + a21 * f1 + a22 * f2)
        if braking and w < 0.0:
            w = 0.0  # the brake cannot turn the wheel backwards: it locks within this substep
            g1 = 0.0
        # Phi = I + h A + h^2/2 A^2
        b00 = 1.0 + h * a00 + hh * (a00 * a00 + a01 * a10 + a02 * a20)
        b01 = h * a01 + hh * (a00 * a01 + a01 * a11 + a02 * a21)
        b02 = h * a02 + hh * (a00 * a02 + a01 * a12 + a02 * a22)
        b10 = h * a10 + hh * (a10 * a00 + a11 * a10 + a12 * a20)
        b11 = 1.0 + h * a11 + hh * (a10 * a01 + a11 * a11 + a12 * a21)
        b12 = h * a12 + hh * (a10 * a02 + a11 * a12 + a12 * a22)
        b20 = h * a20 + hh * (a20 * a00 + a21 * a10 + a22 * a20)
        b21 = h * a21 + hh * (a20 * a01 + a21 * a11 + a22 * a21)
        b22 = 1.0 + h * a22 + hh * (a20 * a02 + a21 * a12 + a22 * a22)
        # M = Phi P, then P = M Phi^T + Qc h (upper triangle only: symmetric by construction)
        m00 = b00 * p00 + b01 * p01 + b02 * p02
        m01 = b00 * p01 + b01 * p11 + b02 * p12
        m02 = b00 * p02 + b01 * p12 + b02 * p22
        m10 = b10 * p00 + b11 * p01 + b12 * p02
        m11 = b10 * p01 + b11 * p11 + b12 * p12
        m12 = b10 * p02 + b11 * p12 + b12 * p22
        m20 = b20 * p00 + b21 * p01 + b22 * p02
        m21 = b20 * p01 + b21 * p11 + b22 * p12
        m22 = b20 * p02 + b21 * p12 + b22 * p22
        p00 = m00 * b00 + m01 * b01 + m02 * b02 + q0 * h
        p01 = m00 * b10 + m01 * b11 + m02 * b12
        p02 = m00 * b20 + m01 * b21 + m02 * b22
        p11 = m10 * b10 + m11 * b11 + m12 * b12 + q1 * h
        p12 = m10 * b20 + m11 * b21 + m12 * b22
        p22 = m20 * b20 + m21 * b21 + m22 * b22 + q2 * h
        # sensitivity: W = Phi W + (h I + h^2/2 A) G
        s0, s1, s2 = (
            b00 * s0 + b01 * s1 + b02 * s2 + h * g0 + hh * (a00 * g0 + a01 * g1 + a02 * g2),
            b10 * s0 + b11 * s1 + b12 * s2 + h * g1 + hh * (a10 * g0 + a11 * g1 + a12 * g2),
            b20 * s0 + b21 * s1 + b22 * s2 + h * g2 + hh * (a20 * g0 + a21 * g1 + a22 * g2),
        )
    return (v, w, z), (p00, p01, p02, p11, p12, p22), (s0, s1, s2), (g0, g1, g2)


def sym_to_rows(P: Sym3) -> list[list[float]]:
    p00, p01, p02, p11, p12, p22 = P
    return [[p00, p01, p02], [p01, p11, p12], [p02, p12, p22]]


def is_covariance(P: Sym3) -> bool:
    """Finite, positive diagonal, and positive leading minors (a cheap PSD check for 3x3)."""
    p00, p01, p02, p11, p12, p22 = P
    # a finite sum means every entry is finite (an inf or NaN entry makes the sum inf or NaN);
    # only a non-finite sum (possibly an overflow of finite entries) needs the per-entry test
    if not is_finite(p00 + p01 + p02 + p11 + p12 + p22) and not all(math.isfinite(q) for q in P):
        return False
    if p00 <= 0.0 or p11 <= 0.0 or p22 <= 0.0:
        return False
    if not p00 * p11 - p01 * p01 >= -1e-12 * p00 * p11:  # leading 2x2 minor (NaN fails)
        return False
    det = (
        p00 * (p11 * p22 - p12 * p12)
        - p01 * (p01 * p22 - p12 * p02)
        + p02 * (p01 * p12 - p11 * p02)
    )
    return det >= -1e-9 * (p00 * p11 * p22)


#: augmented covariance of (v, omega, z, theta): (p00, p01, p02, p03, p11, p12, p13, p22, p23, p33)
Sym4 = tuple[float, float, float, float, float, float, float, float, float, float]


def propagate_augmented(
    x: Vec3,
    P: Sym4,
    u: float,
    theta: float,
    dt_s: float,
    q_c: Vec3,
    q_theta: float,
    p: VehicleParams,
    max_substep_s: float,
) -> tuple[Vec3, Sym4, float]:
    """Propagate ``x`` and the covariance of ``(x, theta)`` over ``dt_s``; theta is a random walk.

    The augmented transition of a substep is ``[[Phi, Gamma], [0, 1]]`` with ``Phi`` as in
    :func:`propagate` and ``Gamma = (hI + h^2/2 A) G``. With ``c = P_x,theta`` and
    ``p = P_theta,theta``: ``M = Phi P_xx + Gamma c^T``, ``c <- Phi c + Gamma p``,
    ``P_xx <- M Phi^T + c Gamma^T + Qc h``, ``p <- p + q_theta h``. Same substeps, stiffness limit
    and brake lock as :func:`propagate`. Returns ``(x, P, d omega'/d theta)`` of the last substep.
    """
    v, w, z = x
    p00, p01, p02, p03, p11, p12, p13, p22, p23, p33 = P
    q0, q1, q2 = q_c
    g1 = 0.0
    k = constants(p)
    braking = u < 0.0
    remaining = dt_s
    while remaining > 0.0:
        f0, f1, f2, a00, a01, a02, a10, a11, a12, a20, a21, a22, g0, g1, g2, _ = linearise_flat(
            v, w, z, u, theta, k
        )
        if braking and w <= 0.0 and f1 <= 0.0:  # brake lock (module doc)
            w = 0.0
            f1 = g1 = a10 = a11 = a12 = 0.0
        # stiff = max(|a00|, |a11|, |a22|), written out (no builtin call; same result as max)
        stiff = abs(a00)
        if abs(a11) > stiff:
            stiff = abs(a11)
        if abs(a22) > stiff:
            stiff = abs(a22)
        h = remaining if remaining <= max_substep_s else max_substep_s
        if h * stiff > STIFF_LIMIT:
            h = STIFF_LIMIT / stiff
        remaining -= h
        if remaining < 1e-12:
            remaining = 0.0
        hh = 0.5 * h * h
        v += h * f0 + hh * (a00 * f0 + a01 * f1 + a02 * f2)
        w += h * f1 + hh * (a10 * f0 + a11 * f1 + a12 * f2)
        z += h * f2 + hh * (a20 * f0 + a21 * f1 + a22 * f2)
        if braking and w < 0.0:
            w = 0.0  # the brake cannot turn the wheel backwards: it locks within this substep
            g1 = 0.0
        b00 = 1.0 + h * a00 + hh * (a00 * a00 + a01 * a10 + a02 * a20)
        b01 = h * a01 + hh * (a00 * a01 + a01 * a11 + a02 * a21)
        b02 = h * a02 + hh * (a00 * a02 + a01 * a12 + a02 * a22)
        b10 = h * a10 + hh * (a10 * a00 + a11 * a10 + a12 * a20)
        b11 = 1.0 + h * a11 + hh * (a10 * a01 + a11 * a11 + a12 * a21)
        b12 = h * a12 + hh * (a10 * a02 + a11 * a12 + a12 * a22)
        b20 = h * a20 + hh * (a20 * a00 + a21 * a10 + a22 * a20)
        b21 = h * a21 + hh * (a20 * a01 + a21 * a11 + a22 * a21)
        b22 = 1.0 + h * a22 + hh * (a20 * a02 + a21 * a12 + a22 * a22)
        c0 = h * g0 + hh * (a00 * g0 + a01 * g1 + a02 * g2)  # Gamma
        c1 = h * g1 + hh * (a10 * g0 + a11 * g1 + a12 * g2)
        c2 = h * g2 + hh * (a20 * g0 + a21 * g1 + a22 * g2)
        # M = Phi P_xx + Gamma c^T
        m00 = b00 * p00 + b01 * p01 + b02 * p02 + c0 * p03
        m01 = b00 * p01 + b01 * p11 + b02 * p12 + c0 * p13
        m02 = b00 * p02 + b01 * p12 + b02 * p22 + c0 * p23
        m10 = b10 * p00 + b11 * p01 + b12 * p02 + c1 * p03
        m11 = b10 * p01 + b11 * p11 + b12 * p12 + c1 * p13
        m12 = b10 * p02 + b11 * p12 + b12 * p22 + c1 * p23
        m20 = b20 * p00 + b21 * p01 + b22 * p02 + c2 * p03
        m21 = b20 * p01 + b21 * p11 + b22 * p12 + c2 * p13
        m22 = b20 * p02 + b21 * p12 + b22 * p22 + c2 * p23
        # c <- Phi c + Gamma p
        p03, p13, p23 = (
            b00 * p03 + b01 * p13 + b02 * p23 + c0 * p33,
            b10 * p03 + b11 * p13 + b12 * p23 + c1 * p33,
            b20 * p03 + b21 * p13 + b22 * p23 + c2 * p33,
        )
        # P_xx <- M Phi^T + c Gamma^T + Qc h (upper triangle; symmetric by construction)
        p00 = m00 * b00 + m01 * b01 + m02 * b02 + p03 * c0 + q0 * h
        p01 = m00 * b10 + m01 * b11 + m02 * b12 + p03 * c1
        p02 = m00 * b20 + m01 * b21 + m02 * b22 + p03 * c2
        p11 = m10 * b10 + m11 * b11 + m12 * b12 + p13 * c1 + q1 * h
        p12 = m10 * b20 + m11 * b21 + m12 * b22 + p13 * c2
        p22 = m20 * b20 + m21 * b21 + m22 * b22 + p23 * c2 + q2 * h
        p33 += q_theta * h
    P_new: Sym4 = (p00, p01, p02, p03, p11, p12, p13, p22, p23, p33)
    return (v, w, z), P_new, g1


def joseph_omega_update3(P: Sym3, S: float, k: Vec3) -> Sym3:
    """:func:`joseph_omega_update4` for the 3-state covariance."""
    p00, p01, p02, p11, p12, p22 = P
    a0, a1, a2 = p01, p11, p12
    k0, k1, k2 = k
    return (
        p00 - 2.0 * k0 * a0 + S * k0 * k0,
        p01 - k0 * a1 - a0 * k1 + S * k0 * k1,
        p02 - k0 * a2 - a0 * k2 + S * k0 * k2,
        p11 - 2.0 * k1 * a1 + S * k1 * k1,
        p12 - k1 * a2 - a1 * k2 + S * k1 * k2,
        p22 - 2.0 * k2 * a2 + S * k2 * k2,
    )


def joseph_omega_update4(P: Sym4, S: float, k: tuple[float, float, float, float]) -> Sym4:
    """Joseph-form update of a 4-state covariance measured through omega (``H = e_1``).

    ``P - K a^T - a K^T + S K K^T`` with ``a = P H^T`` and ``S = H P H^T + R``: symmetric and PSD
    for any gain ``k`` (also a "consider" gain with its theta entry replaced or zeroed).
    """
    p00, p01, p02, p03, p11, p12, p13, p22, p23, p33 = P
    a0, a1, a2, a3 = p01, p11, p12, p13
    k0, k1, k2, k3 = k
    return (
        p00 - 2.0 * k0 * a0 + S * k0 * k0,
        p01 - k0 * a1 - a0 * k1 + S * k0 * k1,
        p02 - k0 * a2 - a0 * k2 + S * k0 * k2,
        p03 - k0 * a3 - a0 * k3 + S * k0 * k3,
        p11 - 2.0 * k1 * a1 + S * k1 * k1,
        p12 - k1 * a2 - a1 * k2 + S * k1 * k2,
        p13 - k1 * a3 - a1 * k3 + S * k1 * k3,
        p22 - 2.0 * k2 * a2 + S * k2 * k2,
        p23 - k2 * a3 - a2 * k3 + S * k2 * k3,
        p33 - 2.0 * k3 * a3 + S * k3 * k3,
    )


def sym4_to_rows(P: Sym4) -> list[list[float]]:
    p00, p01, p02, p03, p11, p12, p13, p22, p23, p33 = P
    return [[p00, p01, p02, p03], [p01, p11, p12, p13], [p02, p12, p22, p23], [p03, p13, p23, p33]]


def is_covariance4(P: Sym4) -> bool:
    """Finite and positive definite (Cholesky on the 4x4, written out)."""
    p00, p01, p02, p03, p11, p12, p13, p22, p23, p33 = P
    # finite sum => every entry finite (see is_covariance); else the per-entry test decides
    if not is_finite(p00 + p01 + p02 + p03 + p11 + p12 + p13 + p22 + p23 + p33) and not all(
        math.isfinite(q) for q in P
    ):
        return False
    if p00 <= 0.0:
        return False
    l00 = math.sqrt(p00)
    l10, l20, l30 = p01 / l00, p02 / l00, p03 / l00
    d1 = p11 - l10 * l10
    if d1 <= 0.0:
        return False
    l11 = math.sqrt(d1)
    l21, l31 = (p12 - l20 * l10) / l11, (p13 - l30 * l10) / l11
    d2 = p22 - l20 * l20 - l21 * l21
    if d2 <= 0.0:
        return False
    l22 = math.sqrt(d2)
    l32 = (p23 - l30 * l20 - l31 * l21) / l22
    return p33 - l30 * l30 - l31 * l31 - l32 * l32 > 0.0
