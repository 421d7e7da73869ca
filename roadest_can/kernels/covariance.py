"""The EKFs' measurement update and covariance checks on upper-triangle tuples.

Both filters measure ``omega`` (``H = e_1``), so the innovation variance is the scalar
``S = H P H^T + R`` and the update needs no matrix inverse. The covariance update is the Joseph
form, which stays symmetric and positive semi-definite for any gain (also a "consider" gain with
its theta entry replaced or zeroed); the textbook ``(I - K H) P`` does not. Covariances are the
tuples of :mod:`roadest_can.kernels.propagate` (``Sym3``, ``Sym4``).
"""

from __future__ import annotations

import math

from roadest_can.kernels.propagate import Sym3, Sym4, Vec3


def _finite(value: float) -> bool:
    """``math.isfinite`` as arithmetic (``x - x`` is 0 for a finite float, NaN otherwise):
    compiled, two C operations instead of a call into the math module."""
    return value - value == 0.0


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
    for any gain ``k``.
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


def is_covariance(P: Sym3) -> bool:
    """Finite, positive diagonal, and positive leading minors (a cheap PSD check for 3x3)."""
    p00, p01, p02, p11, p12, p22 = P
    # a finite sum means every entry is finite (an inf or NaN entry makes the sum inf or NaN);
    # only a non-finite sum (possibly an overflow of finite entries) needs the per-entry test
    if not _finite(p00 + p01 + p02 + p11 + p12 + p22) and not all(math.isfinite(q) for q in P):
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


def is_covariance4(P: Sym4) -> bool:
    """Finite and positive definite (Cholesky on the 4x4, written out)."""
    p00, p01, p02, p03, p11, p12, p13, p22, p23, p33 = P
    # finite sum => every entry finite (see is_covariance); else the per-entry test decides
    if not _finite(p00 + p01 + p02 + p03 + p11 + p12 + p13 + p22 + p23 + p33) and not all(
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


def sym_to_rows(P: Sym3) -> list[list[float]]:
    """``P`` as a full 3x3 list of rows."""
    p00, p01, p02, p11, p12, p22 = P
    return [[p00, p01, p02], [p01, p11, p12], [p02, p12, p22]]


def sym4_to_rows(P: Sym4) -> list[list[float]]:
    """``P`` as a full 4x4 list of rows."""
    p00, p01, p02, p03, p11, p12, p13, p22, p23, p33 = P
    return [[p00, p01, p02, p03], [p01, p11, p12, p13], [p02, p12, p22, p23], [p03, p13, p23, p33]]
