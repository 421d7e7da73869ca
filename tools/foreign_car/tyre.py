"""Pacejka's Magic Formula for the longitudinal force of a tyre (Pacejka, *Tyre and Vehicle
Dynamics*, 3rd ed., ch. 4), per road surface.

    Fx = Fz D sin(C atan(B k - E (B k - atan(B k)))),   BCD = the slip stiffness per unit load

``D`` is the peak friction coefficient: ``max Fx / Fz = D`` for ``C > 1``, at the slip
``k_peak``. ``D = mu_max (1 - load_sensitivity (Fz - Fz0) / Fz0)`` (a tyre's friction falls
slightly with load); ``mu_max`` at the nominal load ``Fz0`` is the road's truth.
"""

from __future__ import annotations

import math
from dataclasses import dataclass


@dataclass(frozen=True)
class Surface:
    """One road surface under one tyre: the peak friction (truth) and the curve's shape."""

    name: str
    mu_max: float  #: peak friction coefficient at the nominal load (the truth)
    stiffness: float  #: BCD, d(Fx/Fz)/dk at k = 0, per unit slip
    shape_c: float  #: C
    curvature_e: float  #: E (<= 1)

    def force_coefficient(self, slip: float, load_ratio: float, load_sensitivity: float) -> float:
        """Fx / Fz at the slip ratio ``slip`` and ``Fz / Fz0 = load_ratio``."""
        d = self.mu_max * (1.0 - load_sensitivity * (load_ratio - 1.0))
        b = self.stiffness / (self.shape_c * self.mu_max)
        bk = b * slip
        return d * math.sin(self.shape_c * math.atan(bk - self.curvature_e * (bk - math.atan(bk))))

    def peak_slip(self) -> float:
        """The slip of the peak (nominal load), by a scan: where ``Fx / Fz`` is largest."""
        best, arg = -1.0, 0.0
        for n in range(1, 4001):
            k = n * 1e-4
            f = self.force_coefficient(k, 1.0, 0.0)
            if f > best:
                best, arg = f, k
        return arg


#: Tyre set "slope": the slip stiffness falls with the road's friction, as Gustafsson measured
#: (Automatica 33(6), 1997: slip slopes of 30-50 on dry asphalt, lower on wet, snow and ice);
#: shape factors of a passenger-car tyre (C 1.6-1.7, Pacejka ch. 4). Peak slips
#: (``Surface.peak_slip``): dry 0.09, wet 0.06, snow 0.05, ice 0.03.
SLOPE_SET = {
    "dry": Surface("dry", 1.0, 34.0, 1.65, 0.6),
    "wet": Surface("wet", 0.7, 30.0, 1.65, 0.4),
    "snow": Surface("snow", 0.3, 16.0, 1.5, 0.0),
    "ice": Surface("ice", 0.1, 8.0, 1.5, -0.2),
}

#: Tyre set "table": the shape factors B, C, E of the widely used textbook table of the
#: Magic Formula per surface (dry tarmac B 10 C 1.9 E 0.97; wet B 12 C 2.3 E 1; snow B 5 C 2
#: E 1; ice B 4 C 2 E 1; e.g. MathWorks' "Tire-Road Interaction (Magic Formula)" block), with
#: the peak D set to this check's mu_max (the table's wet D 0.82 would be DRY by the
#: project's thresholds, roadest_can/vehicle/road_class.py). BCD = B C D: its slopes are very
#: soft on snow and ice (3.0 and 0.8 per unit slip) and its peaks far out (dry 0.18, wet 0.09,
#: snow 0.31, ice 0.39).
TABLE_SET = {
    "dry": Surface("dry", 1.0, 10.0 * 1.9 * 1.0, 1.9, 0.97),
    "wet": Surface("wet", 0.7, 12.0 * 2.3 * 0.7, 2.3, 1.0),
    "snow": Surface("snow", 0.3, 5.0 * 2.0 * 0.3, 2.0, 1.0),
    "ice": Surface("ice", 0.1, 4.0 * 2.0 * 0.1, 2.0, 1.0),
}

TYRE_SETS = {"slope": SLOPE_SET, "table": TABLE_SET}
