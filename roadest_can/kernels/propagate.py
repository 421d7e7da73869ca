"""Discrete-time propagation of the LuGre wheel model for the EKFs: state, covariance, sensitivity.

The continuous model ``x' = f(x, u, theta)`` (:mod:`roadest_can.kernels.lugre`) is propagated from
one time to the next with the torque held (zero-order hold) in substeps of at most
``max_substep_s``. Each substep of length ``h`` linearises once at its start (``A = df/dx``,
``G = df/dtheta``) and uses the second-order Taylor (exponential-integrator) step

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
:mod:`roadest_can.physics.simulator`). So while ``u < 0``, ``omega <= 0`` and the model's ``omega'``
is not positive (the brake can hold what the tyre pushes), a substep is *locked*: ``omega'`` and
its row of ``A`` and ``G`` are zero (omega is held at 0 and theta has no effect on it); after any
substep under braking ``omega`` is clamped to ``>= 0``. The returned ``df/dtheta`` of a locked
substep has ``G[1] = 0``, so the PI-EKF sees no sensitivity and holds theta.

:class:`Substep` is that one substep (length, state, ``A``, ``G``, ``Phi``), shared by the two
covariance forms the filters carry: :func:`propagate` (``P`` of ``x`` given theta, with the
sensitivity ``W``; the PI-EKF) and :func:`propagate_augmented` (the joint covariance of
``(x, theta)``, theta a random walk; change_ekf and the PI-EKF's reset hold). Covariances are
tuples of their upper-triangle entries; on 3 and 4 states plain float arithmetic is several times
faster than numpy calls (the numpy form is the test's reference, ``tests/kernels/test_kernels.py``).
"""

from __future__ import annotations

from roadest_can.kernels.lugre import LugreConstants, linearise

#: P as (p00, p01, p02, p11, p12, p22)
Sym3 = tuple[float, float, float, float, float, float]
#: augmented covariance of (v, omega, z, theta): (p00, p01, p02, p03, p11, p12, p13, p22, p23, p33)
Sym4 = tuple[float, float, float, float, float, float, float, float, float, float]
Vec3 = tuple[float, float, float]

#: a substep never makes ``h * |A_ii|`` larger than this (inside the Taylor-2 stability interval)
STIFF_LIMIT = 1.0
#: s, a remainder of an interval shorter than this is dropped (rounding of the substep lengths)
MIN_REMAINDER_S = 1e-12


class Substep:
    """One substep of the propagation (module doc), with the torque ``u`` and ``theta`` held.

    :meth:`take` linearises at ``(v, w, z)``, chooses ``h``, and leaves the state after the
    substep in ``v, w, z``, the (lock-adjusted) ``A`` in ``aij``, ``G`` in ``g0..g2`` and
    ``Phi = I + h A + h^2/2 A^2`` in ``bij``.
    """

    def __init__(self, k: LugreConstants, u: float, theta: float, max_substep_s: float) -> None:
        self.k = k
        self.u = u
        self.theta = theta
        self.max_substep_s = max_substep_s
        self.braking = u < 0.0
        self.h = self.hh = 0.0  #: s, substep length; h^2/2
        self.v = self.w = self.z = 0.0
        self.a00 = self.a01 = self.a02 = self.a10 = self.a11 = self.a12 = 0.0
        self.a20 = self.a21 = self.a22 = 0.0
        self.g0 = self.g1 = self.g2 = 0.0
        self.b00 = self.b01 = self.b02 = self.b10 = self.b11 = self.b12 = 0.0
        self.b20 = self.b21 = self.b22 = 0.0

    def take(self, v: float, w: float, z: float, remaining_s: float) -> float:
        """One substep from ``(v, w, z)`` within ``remaining_s``; returns what remains."""
        lin = linearise(v, w, z, self.u, self.theta, self.k)
        f0, f1, f2 = lin.f0, lin.f1, lin.f2
        a00, a01, a02 = lin.a00, lin.a01, lin.a02
        a10, a11, a12 = lin.a10, lin.a11, lin.a12
        a20, a21, a22 = lin.a20, lin.a21, lin.a22
        g0, g1, g2 = lin.g0, lin.g1, lin.g2
        if self.braking and w <= 0.0 and f1 <= 0.0:  # brake lock (module doc)
            w = 0.0
            f1 = g1 = a10 = a11 = a12 = 0.0
        # stiff = max(|a00|, |a11|, |a22|), written out: compiled, a call of the builtin costs more
        stiff = abs(a00)
        if abs(a11) > stiff:
            stiff = abs(a11)
        if abs(a22) > stiff:
            stiff = abs(a22)
        h = remaining_s if remaining_s <= self.max_substep_s else self.max_substep_s
        if h * stiff > STIFF_LIMIT:
            h = STIFF_LIMIT / stiff
        remaining_s -= h
        if remaining_s < MIN_REMAINDER_S:
            remaining_s = 0.0
        hh = 0.5 * h * h
        # state: x + h f + h^2/2 A f
        v += h * f0 + hh * (a00 * f0 + a01 * f1 + a02 * f2)
        w += h * f1 + hh * (a10 * f0 + a11 * f1 + a12 * f2)
        z += h * f2 + hh * (a20 * f0 + a21 * f1 + a22 * f2)
        if self.braking and w < 0.0:
            w = 0.0  # the brake cannot turn the wheel backwards: it locks within this substep
            g1 = 0.0
        self.h, self.hh, self.v, self.w, self.z = h, hh, v, w, z
        self.a00, self.a01, self.a02 = a00, a01, a02
        self.a10, self.a11, self.a12 = a10, a11, a12
        self.a20, self.a21, self.a22 = a20, a21, a22
        self.g0, self.g1, self.g2 = g0, g1, g2
        # Phi = I + h A + h^2/2 A^2
        self.b00 = 1.0 + h * a00 + hh * (a00 * a00 + a01 * a10 + a02 * a20)
        self.b01 = h * a01 + hh * (a00 * a01 + a01 * a11 + a02 * a21)
        self.b02 = h * a02 + hh * (a00 * a02 + a01 * a12 + a02 * a22)
        self.b10 = h * a10 + hh * (a10 * a00 + a11 * a10 + a12 * a20)
        self.b11 = 1.0 + h * a11 + hh * (a10 * a01 + a11 * a11 + a12 * a21)
        self.b12 = h * a12 + hh * (a10 * a02 + a11 * a12 + a12 * a22)
        self.b20 = h * a20 + hh * (a20 * a00 + a21 * a10 + a22 * a20)
        self.b21 = h * a21 + hh * (a20 * a01 + a21 * a11 + a22 * a21)
        self.b22 = 1.0 + h * a22 + hh * (a20 * a02 + a21 * a12 + a22 * a22)
        return remaining_s


def propagate(
    x: Vec3,
    P: Sym3,
    W: Vec3,
    u: float,
    theta: float,
    dt_s: float,
    q_c: Vec3,
    k: LugreConstants,
    max_substep_s: float,
) -> tuple[Vec3, Sym3, Vec3, Vec3]:
    """Propagate ``(x, P, W)`` over ``dt_s`` with torque ``u``; also return the last ``df/dtheta``.

    ``q_c`` is the diagonal of the continuous process-noise spectral density (v, omega, z).
    """
    v, w, z = x
    p00, p01, p02, p11, p12, p22 = P
    s0, s1, s2 = W
    q0, q1, q2 = q_c
    s = Substep(k, u, theta, max_substep_s)
    remaining = dt_s
    while remaining > 0.0:
        remaining = s.take(v, w, z, remaining)
        v, w, z, h, hh = s.v, s.w, s.z, s.h, s.hh
        b00, b01, b02, b10, b11, b12 = s.b00, s.b01, s.b02, s.b10, s.b11, s.b12
        b20, b21, b22 = s.b20, s.b21, s.b22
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
        g0, g1, g2 = s.g0, s.g1, s.g2
        s0, s1, s2 = (
            b00 * s0 + b01 * s1 + b02 * s2 + h * g0 + hh * (s.a00 * g0 + s.a01 * g1 + s.a02 * g2),
            b10 * s0 + b11 * s1 + b12 * s2 + h * g1 + hh * (s.a10 * g0 + s.a11 * g1 + s.a12 * g2),
            b20 * s0 + b21 * s1 + b22 * s2 + h * g2 + hh * (s.a20 * g0 + s.a21 * g1 + s.a22 * g2),
        )
    return (v, w, z), (p00, p01, p02, p11, p12, p22), (s0, s1, s2), (s.g0, s.g1, s.g2)


def propagate_augmented(
    x: Vec3,
    P: Sym4,
    u: float,
    theta: float,
    dt_s: float,
    q_c: Vec3,
    q_theta: float,
    k: LugreConstants,
    max_substep_s: float,
) -> tuple[Vec3, Sym4, float]:
    """Propagate ``x`` and the covariance of ``(x, theta)`` over ``dt_s``; theta is a random walk.

    The augmented transition of a substep is ``[[Phi, Gamma], [0, 1]]`` with ``Phi`` as in
    :func:`propagate` and ``Gamma = (hI + h^2/2 A) G``. With ``c = P_x,theta`` and
    ``p = P_theta,theta``: ``M = Phi P_xx + Gamma c^T``, ``c <- Phi c + Gamma p``,
    ``P_xx <- M Phi^T + c Gamma^T + Qc h``, ``p <- p + q_theta h``. Returns
    ``(x, P, d omega'/d theta)`` of the last substep.
    """
    v, w, z = x
    p00, p01, p02, p03, p11, p12, p13, p22, p23, p33 = P
    q0, q1, q2 = q_c
    s = Substep(k, u, theta, max_substep_s)
    remaining = dt_s
    while remaining > 0.0:
        remaining = s.take(v, w, z, remaining)
        v, w, z, h, hh = s.v, s.w, s.z, s.h, s.hh
        b00, b01, b02, b10, b11, b12 = s.b00, s.b01, s.b02, s.b10, s.b11, s.b12
        b20, b21, b22 = s.b20, s.b21, s.b22
        g0, g1, g2 = s.g0, s.g1, s.g2
        c0 = h * g0 + hh * (s.a00 * g0 + s.a01 * g1 + s.a02 * g2)  # Gamma
        c1 = h * g1 + hh * (s.a10 * g0 + s.a11 * g1 + s.a12 * g2)
        c2 = h * g2 + hh * (s.a20 * g0 + s.a21 * g1 + s.a22 * g2)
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
    return (v, w, z), (p00, p01, p02, p03, p11, p12, p13, p22, p23, p33), s.g1
