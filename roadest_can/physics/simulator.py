"""The truth: a one-wheel LuGre plant integrated accurately, with the brake as Coulomb friction.

:class:`WheelPlant` is stateful and advances by intervals with the torque and theta held (zero-order
hold), as the virtual ECU and :func:`simulate` need. Inside an interval it takes fixed RK4 substeps
of at most ``max_substep_s``; the right-hand side is the model of
:mod:`roadest_can.kernels.lugre` (the estimators' own, same smoothing, same model form).

**Integration.** Classical RK4, ``h = dt/ceil(dt/max_substep_s)``. The stiff bristle mode is
about -150 .. -1000 1/s on this model (``lambda*h`` at most 0.5 at the default 0.5 ms, well inside
RK4's stability limit of 2.8). Over the 12 s paper scenario the default substep is within 3e-8 of
each state's scale (max |x_i|) of a DOP853 run at rtol 1e-12, and within 4e-7 of
``solve_ivp(method="LSODA", rtol=1e-9, atol=1e-12)``, which is LSODA's own error
(``tests/physics/test_plant_accuracy.py`` checks 1e-6). At 1 ms the error grows to 6e-7 (in z, after
the theta step); 0.25 ms gives 2e-9 at 1.5 times the cost.

**Brake.** The bare equations let a brake torque (``u < 0``) drive the wheel backwards once it
stops. Here a negative torque is a brake: a Coulomb friction torque of magnitude ``b = -u`` that
opposes the wheel's rotation, ``-b*sign(omega)``. When omega reaches 0 under braking (found inside
the substep by bisection) the wheel locks: omega stays exactly 0 while the torque the tyre puts on
the wheel, ``|-r*F_w|``, is at most ``b`` (static friction holds it), and the wheel is released,
turning the way the tyre pushes it, at the instant that torque exceeds ``b`` (bisection again).
While the wheel turns forwards under braking, ``-b*sign(omega) = u``: the plant is exactly the
estimator's model. A positive torque drives the wheel whichever way it turns.
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from roadest_can.errors import InvalidInputError
from roadest_can.kernels.lugre import LugreConstants, derivatives, linearise
from roadest_can.physics.params import VehicleParams, load_vehicle_params
from roadest_can.physics.scenario import Scenario

log = logging.getLogger(__name__)

#: s, default largest RK4 substep (accuracy measured in tests/physics/test_plant_accuracy.py)
DEFAULT_MAX_SUBSTEP_S = 5e-4
#: m/s, floor of the reference speed in :attr:`WheelPlant.slip` (0 slip at standstill)
SLIP_SPEED_FLOOR_M_S = 1e-3
_BISECTION_STEPS = 48  # locates an event to 2**-48 of the substep (~2e-18 s at 0.5 ms)
_MAX_EVENTS_PER_SUBSTEP = 6  # lock/release switches handled within one substep

Vec3 = tuple[float, float, float]


def _rates_locked(v: float, z: float, theta: float, k: LugreConstants) -> Vec3:
    """(v', z', tyre torque on the wheel [N m]) with omega held at 0."""
    lin = linearise(v, 0.0, z, 0.0, theta, k)
    return lin.f0, lin.f2, -k.r * lin.wheel_force_n


def _rk4(v: float, w: float, z: float, h: float, u: float, theta: float, k: LugreConstants) -> Vec3:
    a1, b1, c1 = derivatives(v, w, z, u, theta, k)
    hh = 0.5 * h
    a2, b2, c2 = derivatives(v + hh * a1, w + hh * b1, z + hh * c1, u, theta, k)
    a3, b3, c3 = derivatives(v + hh * a2, w + hh * b2, z + hh * c2, u, theta, k)
    a4, b4, c4 = derivatives(v + h * a3, w + h * b3, z + h * c3, u, theta, k)
    h6 = h / 6.0
    return (
        v + h6 * (a1 + 2.0 * (a2 + a3) + a4),
        w + h6 * (b1 + 2.0 * (b2 + b3) + b4),
        z + h6 * (c1 + 2.0 * (c2 + c3) + c4),
    )


def _rk4_locked(
    v: float, z: float, h: float, theta: float, k: LugreConstants
) -> tuple[float, float]:
    a1, c1, _ = _rates_locked(v, z, theta, k)
    hh = 0.5 * h
    a2, c2, _ = _rates_locked(v + hh * a1, z + hh * c1, theta, k)
    a3, c3, _ = _rates_locked(v + hh * a2, z + hh * c2, theta, k)
    a4, c4, _ = _rates_locked(v + h * a3, z + h * c3, theta, k)
    h6 = h / 6.0
    return v + h6 * (a1 + 2.0 * (a2 + a3) + a4), z + h6 * (c1 + 2.0 * (c2 + c3) + c4)


def _check_finite(name: str, value: float) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise InvalidInputError(f"{name} must be a finite number, got {value!r}")
    return float(value)


class WheelPlant:
    """The one-wheel plant, advanced interval by interval, torque and theta held (module doc)."""

    def __init__(
        self,
        params: VehicleParams,
        v0: float,
        omega0: float,
        z0: float = 0.0,
        *,
        max_substep_s: float = DEFAULT_MAX_SUBSTEP_S,
        t0_s: float = 0.0,
        theta0: float = 1.0,
    ) -> None:
        self._params = params
        self._k = LugreConstants(params)
        self._v = _check_finite("v0", v0)
        self._w = _check_finite("omega0", omega0)
        self._z = _check_finite("z0", z0)
        self._t_s = _check_finite("t0_s", t0_s)
        self._theta = _check_finite("theta0", theta0)
        if _check_finite("max_substep_s", max_substep_s) <= 0:
            raise InvalidInputError(f"max_substep_s must be > 0, got {max_substep_s!r}")
        if self._theta <= 0:
            raise InvalidInputError(f"theta0 must be > 0, got {theta0!r}")
        self._max_substep_s = float(max_substep_s)
        self._locked = False
        self._direction = 1.0  # which way the wheel turns (+1 forwards), kept while omega == 0

    @property
    def state(self) -> Vec3:
        """(v [m/s], omega [rad/s], z [m])."""
        return (self._v, self._w, self._z)

    @property
    def t_s(self) -> float:
        """s, plant time (``t0_s`` plus every ``dt_s`` advanced)."""
        return self._t_s

    @property
    def locked(self) -> bool:
        """True while the brake holds the wheel at omega = 0."""
        return self._locked

    @property
    def tyre_force_n(self) -> float:
        """N, tyre force F of eq. (3) now, with the theta of the last interval."""
        return linearise(self._v, self._w, self._z, 0.0, self._theta, self._k).force_n

    @property
    def slip(self) -> float:
        """``v_r / max(|v|, |r*omega|, 1 mm/s)``: -1 locked, < 0 braking, > 0 traction."""
        r_w = self._params.r * self._w
        return (r_w - self._v) / max(abs(self._v), abs(r_w), SLIP_SPEED_FLOOR_M_S)

    def advance(self, dt_s: float, torque_nm: float, theta: float) -> Vec3:
        """Integrate ``dt_s`` seconds with ``torque_nm`` (negative brakes) and ``theta`` held.

        Returns the new state. Raises InvalidInputError (changing nothing) for a negative or
        non-finite ``dt_s``, a non-finite torque or a theta that is not positive and finite.
        """
        dt_s = _check_finite("dt_s", dt_s)
        u = _check_finite("torque_nm", torque_nm)
        theta = _check_finite("theta", theta)
        if dt_s < 0:
            raise InvalidInputError(f"dt_s must be >= 0, got {dt_s!r}")
        if theta <= 0:
            raise InvalidInputError(f"theta must be > 0, got {theta!r}")
        self._theta = theta
        if dt_s == 0:
            return self.state
        n = max(1, math.ceil(dt_s / self._max_substep_s - 1e-9))
        h = dt_s / n
        k = self._k
        v, w, z = self._v, self._w, self._z
        i = 0
        if not self._locked and (u >= 0.0 or w > 0.0):
            # fast path: no brake, or braking a forward-turning wheel (the Coulomb term is u)
            while i < n:
                v1, w1, z1 = _rk4(v, w, z, h, u, theta, k)
                if u < 0.0 and w1 <= 0.0:
                    break  # the wheel stops within this substep: the event path takes over
                v, w, z = v1, w1, z1
                i += 1
            if w != 0.0:
                self._direction = 1.0 if w > 0.0 else -1.0
        self._v, self._w, self._z = v, w, z
        for _ in range(i, n):
            self._substep_with_events(h, u, theta)
        self._t_s += dt_s
        return self.state

    def _substep_with_events(self, h: float, u: float, theta: float) -> None:
        """One substep with the brake's lock and release located inside it (module doc)."""
        k = self._k
        brake = -u if u < 0.0 else 0.0
        drive = u if u > 0.0 else 0.0
        remaining = h
        if not self._locked and brake > 0.0 and self._w == 0.0:
            self._locked = True  # a braked wheel at rest: the hold test below decides
        for _ in range(_MAX_EVENTS_PER_SUBSTEP):
            if remaining <= 0.0:
                return
            v, w, z = self._v, self._w, self._z
            if self._locked:
                torque = drive + _rates_locked(v, z, theta, k)[2]
                if abs(torque) > brake:
                    self._locked = False  # the tyre (or the drive) breaks the wheel free
                    self._direction = 1.0 if torque > 0.0 else -1.0
                    log.debug("wheel released at t = %.6f s", self._t_s)
                    continue
                v1, z1 = _rk4_locked(v, z, remaining, theta, k)
                if abs(drive + _rates_locked(v1, z1, theta, k)[2]) <= brake:
                    self._v, self._z = v1, z1
                    return
                lo, hi = 0.0, remaining  # the holding torque is exceeded within (lo, hi]
                for _ in range(_BISECTION_STEPS):
                    mid = 0.5 * (lo + hi)
                    vm, zm = _rk4_locked(v, z, mid, theta, k)
                    if abs(drive + _rates_locked(vm, zm, theta, k)[2]) > brake:
                        hi = mid
                    else:
                        lo = mid
                self._v, self._z = _rk4_locked(v, z, hi, theta, k)
                remaining -= hi
                log.debug("wheel released at t = %.6f s", self._t_s)
                continue
            s = (1.0 if w > 0.0 else -1.0) if w != 0.0 else self._direction
            u_eff = u if u >= 0.0 else u * s
            v1, w1, z1 = _rk4(v, w, z, remaining, u_eff, theta, k)
            if brake == 0.0 or w1 * s > 0.0:
                self._v, self._w, self._z = v1, w1, z1
                if w1 != 0.0:
                    self._direction = 1.0 if w1 > 0.0 else -1.0
                return
            lo, hi = 0.0, remaining  # omega reaches 0 within (lo, hi]
            for _ in range(_BISECTION_STEPS):
                mid = 0.5 * (lo + hi)
                if _rk4(v, w, z, mid, u_eff, theta, k)[1] * s > 0.0:
                    lo = mid
                else:
                    hi = mid
            self._v, _, self._z = _rk4(v, w, z, hi, u_eff, theta, k)
            self._w = 0.0
            self._locked = True
            remaining -= hi
            log.debug("wheel locked at t = %.6f s", self._t_s)
        # Unreachable with this physics (a lock holds, a release accelerates away from 0); if
        # it happens, finish the substep in the current mode rather than loop.
        log.warning("more than %d lock/release events in one substep", _MAX_EVENTS_PER_SUBSTEP)
        if self._locked:
            self._v, self._z = _rk4_locked(self._v, self._z, remaining, theta, k)
        else:
            s = self._direction
            v1, w1, z1 = _rk4(
                self._v, self._w, self._z, remaining, u if u >= 0 else u * s, theta, k
            )
            self._v, self._w, self._z = v1, (w1 if brake == 0.0 or w1 * s > 0.0 else 0.0), z1


@dataclass(frozen=True)
class SimResult:
    """A simulated run sampled at ``t_k = k/rate_hz`` (N samples)."""

    scenario: Scenario  #: the scenario as run (overrides applied)
    t_s: NDArray[np.float64]  #: (N,) s
    x: NDArray[np.float64]  #: (N, 3) truth at t_k: v [m/s], omega [rad/s], z [m]
    u: NDArray[np.float64]  #: (N,) N m, torque applied from t_k to t_k+1
    theta: NDArray[np.float64]  #: (N,) road condition held from t_k to t_k+1
    y: NDArray[np.float64]  #: (N,) rad/s, measured omega = omega + N(0, R)
    force_n: NDArray[np.float64]  #: (N,) N, tyre force at t_k
    slip: NDArray[np.float64]  #: (N,) slip at t_k (:attr:`WheelPlant.slip`)
    locked: NDArray[np.bool_]  #: (N,) brake holding the wheel at t_k


def simulate(
    scenario: Scenario,
    params: VehicleParams | None = None,
    *,
    rate_hz: float | None = None,
    noise_variance: float | None = None,
    seed: int | None = None,
    max_substep_s: float = DEFAULT_MAX_SUBSTEP_S,
) -> SimResult:
    """Run ``scenario`` on the plant; overrides replace the scenario's rate, R and seed.

    The torque and theta are sampled at ``t_k`` and held until ``t_k+1``; ``y`` adds noise from
    ``numpy.random.default_rng(seed)``.
    """
    overrides = {
        key: value
        for key, value in (("rate_hz", rate_hz), ("noise_variance", noise_variance), ("seed", seed))
        if value is not None
    }
    sc = scenario.replace(**overrides) if overrides else scenario
    p = params if params is not None else load_vehicle_params()
    n = sc.n_samples
    rate = sc.rate_hz
    times = [k / rate for k in range(n)]
    torques = [sc.torque_at(t) for t in times]
    thetas = [sc.theta_at(t) for t in times]
    plant = WheelPlant(p, *sc.initial_state(p), max_substep_s=max_substep_s, theta0=thetas[0])
    model = LugreConstants(p)
    states: list[Vec3] = []
    forces: list[float] = []
    slips: list[float] = []
    locked: list[bool] = []
    for j in range(n):
        states.append(plant.state)
        forces.append(linearise(*plant.state, 0.0, thetas[j], model).force_n)
        slips.append(plant.slip)
        locked.append(plant.locked)
        if j + 1 < n:
            plant.advance(times[j + 1] - times[j], torques[j], thetas[j])
    x = np.array(states)
    rng = np.random.default_rng(sc.seed)
    y = x[:, 1] + rng.normal(0.0, math.sqrt(sc.noise_variance), n)
    return SimResult(
        scenario=sc,
        t_s=np.array(times),
        x=x,
        u=np.array(torques),
        theta=np.array(thetas),
        y=y,
        force_n=np.array(forces),
        slip=np.array(slips),
        locked=np.array(locked, dtype=bool),
    )
