"""The car plant: four LuGre tyres, one body, longitudinal load transfer, drag, rolling resistance.

State ``y = (v, omega_FL, omega_FR, omega_RL, omega_RR, z_FL, z_FR, z_RL, z_RR)`` (body speed
[m/s], wheel speeds [rad/s], bristle deflections [m]) and the distance ``x`` [m] travelled by the
front axle. Per wheel ``i`` (true rolling radius ``r_i``, road ``theta_i``), with the tyre of the
vehicle profile per unit normal load (``roadest_can.physics.lugre`` on a unit-load, unit-mass,
unit-inertia copy of the wheel's parameters, so the model and its Jacobians are the one-wheel
code's)::

    v_ri  = r_i omega_i - v
    z_i'  = v_ri - (theta_i sigma0 |v_ri| / g(v_ri) + kappa r_i |omega_i| / L) z_i
    f_i   = sigma0 z_i + sigma1 z_i' + sigma2 v_ri           (tyre force per unit normal load)
    F_i   = Fn_i f_i
    J omega_i' = T_drive,i - T_brake,i - sigma_omega omega_i - r_i Fn_i fw_i
    m v'  = sum F_i - F_roll - F_drag

``fw_i`` is ``f_i`` without ``sigma2 v_ri`` unless the tyre says ``sigma2_in_wheel_row`` (eq. (7)
as printed, as in the one-wheel model). ``F_drag = rho CdA v |v| / 2``; ``F_roll = f_r m g
tanh(v / 0.1 m/s) cos(alpha)`` (smooth through standstill) and, on a grade ``alpha``
(:meth:`CarPlant.set_grade`, uphill > 0), ``m g sin(alpha)`` join ``F_roll + F_drag`` as the
resistance, and the static loads are ``Fn0_i cos(alpha)``.

**Load transfer.** ``Fn_i = Fn0_i -+ dFn/2`` (front loses what the rear gains when the car speeds
up) with ``dFn = m a h / l``, the profile's :meth:`VehicleProfile.normal_load_n_at`, ``a`` the
specific force ``v' + g sin(alpha)`` (what an accelerometer reads; ``v'`` on a level road). ``v'``
depends on the loads and the loads on ``v'``; the loop is linear and solved in closed form: with
``S = sum Fn0_i f_i``, ``Q = sum s_i f_i / 2`` (``s_i`` -1 front, +1 rear) and ``k = h / l``,
``sum F = (S - Q k (F_roll + F_drag)) / (1 - Q k)``. The loads always sum to ``m g cos(alpha)``.

**Brake.** A brake torque ``b_i >= 0`` is Coulomb friction, ``-b_i sign(omega_i)``. When a braked
wheel's speed would cross zero in a step it locks (omega held at 0) until the other torques on it
exceed ``b_i`` (as :class:`roadest_can.physics.simulator.WheelPlant`, located to one step here).

**Integration.** The bristle mode is very stiff on a car (``theta sigma0 |v_r| / g`` reaches
1e4 1/s at ABS slip on ice; the wheel mode ``Fn sigma1 r^2 / J`` is about 1e3 1/s), so explicit
Runge-Kutta would need steps of microseconds. The plant uses the two-stage Rosenbrock method ROS2
(Verwer, Spee, Blom & Hundsdorfer, SIAM J. Sci. Comput. 20, 1999): L-stable and second order
for any approximation ``W`` of the Jacobian (a W-method), so the load-transfer derivatives are
left out of ``W``. ``W = I - gamma h J`` has arrow structure (``v`` couples to every wheel, each
wheel's ``(omega, z)`` only to itself and ``v``) and is solved by block elimination in closed
form. Inputs (torques, theta) are held over a step (zero-order hold). Accuracy against scipy's
Radau at rtol 1e-10: ``tests/carsim/test_plant.py``.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass

from roadest_can.errors import InvalidInputError
from roadest_can.kernels import lugre
from roadest_can.physics.params import VehicleParams
from roadest_can.vehicle.profile import GRAVITY_M_S2, Axle, VehicleProfile, Wheel

WHEELS: tuple[Wheel, ...] = (Wheel.FL, Wheel.FR, Wheel.RL, Wheel.RR)  #: state order
N_WHEELS = 4
GAMMA = 1.0 + 1.0 / math.sqrt(2.0)  #: ROS2's gamma
ROLL_SPEED_SCALE_M_S = 0.1  #: m/s, tanh smoothing of the rolling resistance through v = 0
DEFAULT_STEP_S = 1e-3  #: s, plant step (accuracy: tests/carsim/test_plant.py)


@dataclass(frozen=True)
class CarParams:
    """What the plant needs of a car, per wheel in :data:`WHEELS` order; SI units."""

    mass_kg: float
    radius_m: tuple[float, ...]  #: true rolling radius per wheel
    inertia_kg_m2: float  #: per wheel
    static_load_n: tuple[float, ...]  #: per wheel, at rest on level ground
    cg_height_m: float
    wheelbase_m: float
    drag_area_m2: float
    air_density_kg_m3: float
    rolling_resistance: float
    driven: tuple[bool, ...]  #: per wheel: the engine drives it
    sigma_omega: float  #: N m s/rad, viscous wheel friction
    tyre: tuple[VehicleParams, ...]  #: per wheel, unit load, mass and inertia (module doc)

    @property
    def weight_n(self) -> float:
        return self.mass_kg * GRAVITY_M_S2


def car_params(profile: VehicleProfile, radius_error: Sequence[float] = (0.0,) * 4) -> CarParams:
    """The plant parameters of ``profile``; wheel ``i`` rolls on ``r_i (1 + radius_error[i])``."""
    if len(radius_error) != N_WHEELS:
        raise InvalidInputError(f"radius_error needs {N_WHEELS} values, got {len(radius_error)}")
    radii = tuple(
        profile.wheel_radius(w) * (1.0 + e) for w, e in zip(WHEELS, radius_error, strict=True)
    )
    tyre = tuple(
        dataclasses.replace(profile.wheel_params(w), r=r, m=1.0, J=1.0, Fn=1.0, sigma_omega=0.0)
        for w, r in zip(WHEELS, radii, strict=True)
    )
    return CarParams(
        mass_kg=profile.mass_kg,
        radius_m=radii,
        inertia_kg_m2=profile.wheel_inertia_kg_m2,
        static_load_n=tuple(profile.static_normal_load_n(w) for w in WHEELS),
        cg_height_m=profile.cg_height_m,
        wheelbase_m=profile.wheelbase_m,
        drag_area_m2=profile.drag_area_m2,
        air_density_kg_m3=profile.air_density_kg_m3,
        rolling_resistance=profile.rolling_resistance,
        driven=tuple(profile.driven_axle.drives(w) for w in WHEELS),
        sigma_omega=profile.tyre.sigma_omega,
        tyre=tyre,
    )


_SIDE = tuple(-1.0 if w.axle is Axle.FRONT else 1.0 for w in WHEELS)  #: load transfer sign


@dataclass
class Forces:
    """The plant's forces at one state: loads, tyre forces, resistances (N) and v' (m/s^2)."""

    normal_load_n: list[float]
    tyre_force_n: list[float]
    rolling_n: float
    drag_n: float
    grade_n: float  #: m g sin(alpha), the weight's component down the slope (uphill > 0)
    accel_m_s2: float


class CarPlant:
    """The car, advanced by :meth:`step` with torques and theta held over the step."""

    def __init__(self, params: CarParams, v0_m_s: float, t0_s: float = 0.0) -> None:
        if not (math.isfinite(v0_m_s) and v0_m_s >= 0):
            raise InvalidInputError(f"v0 must be finite and >= 0, got {v0_m_s}")
        self.p = params
        self.v = v0_m_s
        self.omega = [v0_m_s / r for r in params.radius_m]
        self.z = [0.0] * N_WHEELS
        self.x_m = 0.0
        self.t_s = t0_s
        self.locked = [False] * N_WHEELS
        self._k = params.cg_height_m / params.wheelbase_m
        self._inv_j = 1.0 / params.inertia_kg_m2
        self._tyre_k = [lugre.LugreConstants(t) for t in params.tyre]
        self.set_grade(0.0)

    def set_grade(self, grade_rad: float) -> None:
        """The road's slope under the car (rad, uphill > 0), held until the next call."""
        if not (math.isfinite(grade_rad) and abs(grade_rad) < 0.5):
            raise InvalidInputError(f"grade must be finite and below 0.5 rad, got {grade_rad}")
        self.grade_rad = grade_rad
        self._cos = math.cos(grade_rad)
        self._grade_n = self.p.weight_n * math.sin(grade_rad)

    @property
    def grade_force_n(self) -> float:
        """``m g sin(alpha)``, N: the weight's component against the motion (uphill > 0)."""
        return self._grade_n

    # ---- the model
    def forces(
        self, v: float, omega: Sequence[float], z: Sequence[float], theta: Sequence[float]
    ) -> Forces:
        """Loads and forces at a state (the right-hand side's algebra, module doc)."""
        p = self.p
        f = [0.0] * N_WHEELS
        for i in range(N_WHEELS):
            f[i] = lugre.derivatives(v, omega[i], z[i], 0.0, theta[i], self._tyre_k[i])[0]
        rolling, drag = self.resistances(v)
        fn, total = self._loads(f, rolling + drag)
        resist = rolling + drag + self._grade_n
        return Forces(
            fn,
            [fn[i] * f[i] for i in range(N_WHEELS)],
            rolling,
            drag,
            self._grade_n,
            (total - resist) / p.mass_kg,
        )

    def resistances(self, v: float) -> tuple[float, float]:
        """(rolling resistance, aerodynamic drag) at speed ``v``, N."""
        p = self.p
        rolling = (
            p.rolling_resistance * p.weight_n * self._cos * math.tanh(v / ROLL_SPEED_SCALE_M_S)
        )
        drag = 0.5 * p.air_density_kg_m3 * p.drag_area_m2 * v * abs(v)
        return rolling, drag

    def _loads(self, f: Sequence[float], resist_n: float) -> tuple[list[float], float]:
        """Per-wheel normal loads and the total tyre force for per-unit-load forces ``f``;
        ``resist_n`` is rolling resistance plus drag (the slope's share of the weight acts at the
        centre of gravity and moves no load: the transfer is ``h/l`` times the specific force)."""
        p, k = self.p, self._k
        static = [load * self._cos for load in p.static_load_n]
        s = sum(static[i] * f[i] for i in range(N_WHEELS))
        q = 0.5 * sum(_SIDE[i] * f[i] for i in range(N_WHEELS))
        total = (s - q * k * resist_n) / (1.0 - q * k)
        transfer = k * (total - resist_n)  # = m (v' + g sin(alpha)) h / l
        fn = [static[i] + 0.5 * _SIDE[i] * transfer for i in range(N_WHEELS)]
        return fn, total

    def _rhs(
        self,
        y: Sequence[float],
        drive: Sequence[float],
        brake: Sequence[float],
        theta: Sequence[float],
        jac: bool,
    ) -> tuple[list[float], list[tuple[float, ...]] | None]:
        """``y'`` and, with ``jac``, the Jacobian entries per wheel (see :meth:`_solver`).

        ``brake`` is the signed brake torque, held over the step (its direction is the wheel's at
        the start of the step: a stage evaluated past omega = 0 must not see the brake reverse,
        which would be a spurious equilibrium of the Rosenbrock stages instead of a lock).
        """
        p = self.p
        v = y[0]
        f = [0.0] * N_WHEELS
        fw = [0.0] * N_WHEELS  # -r_i fw_i (the wheel row per unit load)
        zd = [0.0] * N_WHEELS
        lin: list[lugre.Linearisation] = []
        for i in range(N_WHEELS):
            w, z = y[1 + i], y[5 + i]
            lz = lugre.linearise(v, w, z, 0.0, theta[i], self._tyre_k[i])
            if jac:
                lin.append(lz)
            f[i], fw[i], zd[i] = lz.f0, lz.f1, lz.f2
        rolling, drag = self.resistances(v)
        fn, total = self._loads(f, rolling + drag)
        resist = rolling + drag + self._grade_n
        dy = [0.0] * 9
        dy[0] = (total - resist) / p.mass_kg
        for i in range(N_WHEELS):
            w = y[1 + i]
            if self.locked[i]:
                dy[1 + i] = 0.0
            else:
                dy[1 + i] = (drive[i] - brake[i] - p.sigma_omega * w + fn[i] * fw[i]) * self._inv_j
            dy[5 + i] = zd[i]
        if not jac:
            return dy, None
        # d rolling / dv and d drag / dv
        c = math.cosh(v / ROLL_SPEED_SCALE_M_S)
        dres = p.rolling_resistance * p.weight_n * self._cos / (ROLL_SPEED_SCALE_M_S * c * c)
        dres += p.air_density_kg_m3 * p.drag_area_m2 * abs(v)
        inv_m, inv_j = 1.0 / p.mass_kg, self._inv_j
        d00 = -dres * inv_m
        rows: list[tuple[float, ...]] = []
        for i in range(N_WHEELS):
            (a00, a01, a02), (a10, a11, a12), (a20, a21, a22) = lin[i].dfdx
            d00 += fn[i] * a00 * inv_m
            if self.locked[i]:
                jw = (0.0, 0.0, 0.0)
            else:
                jw = (
                    fn[i] * a10 * inv_j,
                    (fn[i] * a11 - p.sigma_omega) * inv_j,
                    fn[i] * a12 * inv_j,
                )
            # (dv'/domega, dv'/dz, domega'/dv, domega'/domega, domega'/dz, dz'/dv, dz'/domega,
            #  dz'/dz)
            rows.append((fn[i] * a01 * inv_m, fn[i] * a02 * inv_m, *jw, a20, a21, a22))
        rows.append((d00,))
        return dy, rows

    @staticmethod
    def _solver(
        rows: list[tuple[float, ...]], gh: float
    ) -> Callable[[Sequence[float]], list[float]]:
        """A solver of ``(I - gh J) x = b`` for the arrow-shaped ``J`` given by ``rows``."""
        d00 = rows[N_WHEELS][0]
        blocks = []
        schur = 1.0 - gh * d00
        for i in range(N_WHEELS):
            r_w, r_z, c_w, b_ww, b_wz, c_z, b_zw, b_zz = rows[i]
            # W entries: row of v: -gh*(r_w, r_z); column of v: -gh*(c_w, c_z); block B
            m11, m12 = 1.0 - gh * b_ww, -gh * b_wz
            m21, m22 = -gh * b_zw, 1.0 - gh * b_zz
            det = m11 * m22 - m12 * m21
            i11, i12, i21, i22 = m22 / det, -m12 / det, -m21 / det, m11 / det
            # u = B^-1 (column of v), row = row of v
            cw, cz = -gh * c_w, -gh * c_z
            u_w, u_z = i11 * cw + i12 * cz, i21 * cw + i22 * cz
            rw, rz = -gh * r_w, -gh * r_z
            schur -= rw * u_w + rz * u_z
            blocks.append((i11, i12, i21, i22, u_w, u_z, rw, rz))

        def solve(b: Sequence[float]) -> list[float]:
            t = []
            acc = b[0]
            for i in range(N_WHEELS):
                i11, i12, i21, i22, _, _, rw, rz = blocks[i]
                bw, bz = b[1 + i], b[5 + i]
                tw, tz = i11 * bw + i12 * bz, i21 * bw + i22 * bz
                t.append((tw, tz))
                acc -= rw * tw + rz * tz
            x0 = acc / schur
            x = [0.0] * 9
            x[0] = x0
            for i in range(N_WHEELS):
                u_w, u_z = blocks[i][4], blocks[i][5]
                x[1 + i] = t[i][0] - u_w * x0
                x[5 + i] = t[i][1] - u_z * x0
            return x

        return solve

    # ---- stepping
    @property
    def state(self) -> list[float]:
        return [self.v, *self.omega, *self.z]

    def step(
        self,
        h_s: float,
        drive_nm: Sequence[float],
        brake_nm: Sequence[float],
        theta: Sequence[float],
    ) -> None:
        """Advance by ``h_s`` with drive torques, brake torque magnitudes and theta held."""
        if not h_s > 0:
            raise InvalidInputError(f"step must be > 0, got {h_s}")
        for name, values in (("drive", drive_nm), ("brake", brake_nm), ("theta", theta)):
            if not math.isfinite(sum(values)):  # a finite sum: every entry is finite
                raise InvalidInputError(f"{name} not finite: {list(values)}")
        if min(brake_nm) < 0:
            raise InvalidInputError(f"brake torques must be >= 0, got {list(brake_nm)}")
        self._unlock(drive_nm, brake_nm, theta)
        y = self.state
        brake = [
            b if w > 0 else (-b if w < 0 else 0.0)
            for b, w in zip(brake_nm, self.omega, strict=True)
        ]
        f0, rows = self._rhs(y, drive_nm, brake, theta, jac=True)
        assert rows is not None
        solve = self._solver(rows, GAMMA * h_s)
        k1 = solve(f0)
        y1 = [y[j] + h_s * k1[j] for j in range(9)]
        f1, _ = self._rhs(y1, drive_nm, brake, theta, jac=False)
        k2 = solve([f1[j] - 2.0 * k1[j] for j in range(9)])
        new = [y[j] + h_s * (1.5 * k1[j] + 0.5 * k2[j]) for j in range(9)]
        if not math.isfinite(sum(new)):
            raise InvalidInputError(f"car plant diverged at t = {self.t_s:.4f} s")
        for i in range(N_WHEELS):
            w_old, w_new = y[1 + i], new[1 + i]
            crossed = (w_old > 0 >= w_new) or (w_old < 0 <= w_new)
            if brake_nm[i] > 0 and crossed and not self.locked[i]:
                self.locked[i] = True
                new[1 + i] = 0.0
            elif self.locked[i]:
                new[1 + i] = 0.0
        self.x_m += 0.5 * h_s * (y[0] + new[0])
        self.v = new[0]
        self.omega = new[1:5]
        self.z = new[5:9]
        self.t_s += h_s

    def _unlock(
        self, drive_nm: Sequence[float], brake_nm: Sequence[float], theta: Sequence[float]
    ) -> None:
        """Release a locked wheel once the torques on it other than the brake exceed it."""
        if not any(self.locked):
            return
        forces = self.forces(self.v, self.omega, self.z, theta)
        for i in range(N_WHEELS):
            if not self.locked[i]:
                continue
            fw = lugre.derivatives(self.v, 0.0, self.z[i], 0.0, theta[i], self._tyre_k[i])[1]
            torque = drive_nm[i] + forces.normal_load_n[i] * fw  # fw is -r F_w per unit load
            if abs(torque) > brake_nm[i]:
                self.locked[i] = False

    def current_forces(self, theta: Sequence[float]) -> Forces:
        return self.forces(self.v, self.omega, self.z, theta)
