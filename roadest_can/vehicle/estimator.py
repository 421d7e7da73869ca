"""The vehicle-level estimator (``kind: vehicle_ekf``): theta from a production car's own bus.

Plain Python and numpy, compiled with mypyc for the car replay's speed (``buildinfo.py``).
Three parts, each small enough to check by hand
(``docs/estimators.md``, "Vehicle mode", gives the equations and what is observable when):

1. **Speed filter** (EKF, state ``(v, b)``): ``v' = a_x - b`` with the accelerometer ``a_x`` as
   input and ``b`` (bias + g sin grade) a random walk; the reference wheels (the undriven axle,
   or every wheel on an all-wheel-drive car) are measurements ``k_i w_i = v (1 + s_i)`` with the
   small-slip prediction ``s_i = mu_i / C0`` and its uncertainty in ``R``. Each wheel's innovation
   is chi-square gated (``NIS > chi2_gate``: dropped, counted ``INNOVATION``). While every wheel
   is braked the accelerometer bridges (the reference's R grows with its expected slip).
2. **Rolling-radius ratios** ``k_i``: calibrated online while coasting (no brake, small force,
   straight speed above ``calib_min_speed_m_s``) as an exponentially weighted mean of
   ``w_ref / w_i``, normalised so that the reference wheels' mean ratio is 1.
3. **Theta** on a grid (a point-mass Bayes filter, exact in one dimension): each driven (or
   braked) wheel gives ``mu_i = F_i / N_i`` from the force (drive-force signal corrected by an
   online offset, else ``m (a_x - bias) + drag + rolling``) and the load transfer; its likelihood
   on the grid is the LuGre steady state ``mu_ss(theta; v_r, v_w)`` of eq. (6) (``z' = 0``: the
   bristle time constant ``L / (kappa v)`` is below 15 ms above 15 m/s) with white noise plus a
   systematic part that no averaging removes. Between samples the posterior is mixed with the
   prior at rate ``theta_mix_per_s`` (the random walk of theta, the PI-EKF's integral gain in
   this filter: tuned for the ISE of eq. (20), ``scripts/vehicle_sweep.py``).

The road class is the most probable class of the posterior and ``confidence`` its probability.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, TypeVar, cast

import numpy as np

from roadest_can.errors import ConfigError, InvalidInputError
from roadest_can.estimators.kinds import EstimatorKind
from roadest_can.protocol.kinds import InputKind
from roadest_can.typed_config import build
from roadest_can.vehicle.profile import GRAVITY_M_S2, TyreParams, VehicleProfile, Wheel
from roadest_can.vehicle.road_class import MU_DRY_MIN, RoadClass, classify_theta

_T = TypeVar("_T")

#: the wheels in Wheel's order (iterating a tuple, not the Enum class, in the per-frame path)
_WHEELS: tuple[Wheel, ...] = tuple(Wheel)

#: the input kind of each wheel's speed
WHEEL_KIND = {
    Wheel.FL: InputKind.WHEEL_FL,
    Wheel.FR: InputKind.WHEEL_FR,
    Wheel.RL: InputKind.WHEEL_RL,
    Wheel.RR: InputKind.WHEEL_RR,
}


@dataclass(frozen=True)
class VehicleEkfConfig:
    """Settings of the vehicle estimator (the ``estimator:`` section with ``kind: vehicle_ekf``)."""

    kind: EstimatorKind = EstimatorKind.VEHICLE_EKF
    #: (m/s)^2, wheel-speed noise of one wheel (quantisation 0.01 km/h plus tyre/road jitter)
    wheel_noise_var: float = 4e-4
    #: (m/s^2)^2/s, random-walk density of the accelerometer bias + grade term b
    q_bias: float = 2e-3
    #: (m/s^2)^2, accelerometer white noise (enters v' as process noise, times dt)
    accel_noise_var: float = 0.05
    #: m/s^2, prior of the accelerometer bias used in the force (grade is physics: kept)
    accel_bias_m_s2: float = 0.0
    #: chi-square gate of a wheel-speed innovation (1 dof; 10.83 is p = 0.001)
    chi2_gate: float = 10.83
    #: relative uncertainty of the small-slip prediction of a reference wheel
    slip_model_rel: float = 1.0
    #: std of a braked reference wheel's slip beyond the small-slip prediction (ABS slips
    #: 5-15 % on ice): while braking, the speed follows the accelerometer
    braked_reference_slip_std: float = 0.03
    #: share of the braking force on the front axle (a brake balance of a passenger car)
    brake_front_share: float = 0.68
    #: m/s^2: a deceleration by the tyres beyond this is a service braking (all four wheels),
    #: pedal or not (ACC and ESP brake without the pedal); below, engine braking (driven axle)
    engine_brake_max_m_s2: float = 0.5
    #: m/s^2 and s: the pedal reported pressed while the tyres accelerate the car by more than
    #: this for this long is a stuck brake signal
    stuck_accel_m_s2: float = 0.5
    stuck_after_s: float = 1.0
    #: theta grid size (log-spaced over the profile's theta_range; 48 over compact_suv's 0.8-20
    #: are 7.1 % apart, about the 6.7 % of the former 40 over 0.8-10)
    grid_points: int = 48
    #: 1/s, mixing rate of the theta posterior with its prior (random walk of theta)
    theta_mix_per_s: float = 0.2
    #: 1/s, mixing rate of the nuisances (tyre stiffness, slip offset: the car, not the road)
    nuisance_mix_per_s: float = 0.005
    #: prior spread of the tyre stiffness around the profile's (log-normal, this ratio = 1 std)
    stiffness_prior_ratio: float = 1.6
    #: white noise of mu measured from force (accelerometer noise over a frame)
    mu_noise_std: float = 0.03
    #: range of the tyre-stiffness nuisance, 1/ratio .. ratio of the profile's slip stiffness
    #: (wear, pressure, temperature, make: real tyres span 20-90 per unit slip); at small slip
    #: it also absorbs a force scale (mass, drive-force calibration)
    stiffness_ratio: float = 2.5
    #: 13 points: 16.5 % apart. With 5 (58 % apart) a car whose tyre fell between two points
    #: (sigma0 x 0.7 of the profile's) had theta make up the difference: 14 s of false low
    #: friction on dry road in scripts/vehicle_calibration_sweep.py, none now
    stiffness_points: int = 13
    #: prior std of the measured axle's slip offset against the speed estimate (the
    #: radius-calibration residual, 0.1-0.2 %, and the speed estimate's slow error)
    slip_offset_std: float = 0.002
    slip_offset_points: int = 9
    #: s between two updates of the theta grid (the frames between are averaged)
    theta_update_s: float = 0.05
    #: s, correlation time of the force residuals (one independent sample per this)
    correlation_s: float = 0.25
    #: nats and s: the grid updates favour a road that has just changed (theta from its prior)
    #: over the posterior by this much (a CUSUM leaking over the window): theta restarts
    change_nats: float = 2.0
    change_window_s: float = 0.25
    #: share of change_nats above which a change is suspected: no class is claimed (the
    #: excitation seen before supports none) until the evidence decays or a change is declared.
    #: 0.15 (0.3 nats): leaving an ice patch under light traction the updates add 0.03-0.2
    #: nats each (near zero slip every class predicts the same force); at 0.5 the hold kept
    #: ICE with OK on the dry road 0.63 s on the foreign car, 0.04 s on car_ice_patch
    change_suspect_share: float = 0.15
    #: s: frames that have left the averages but agree with each other for this long are a
    #: new steady state (a step of slip at a surface change), the averages restart from them
    step_restart_s: float = 0.05
    #: margin below the used friction |F| / (m g) that mu_max may still have (accel noise)
    mu_proof_margin: float = 0.05
    #: excitation: one frame's best fits of two road classes differ by this much log-likelihood
    excitation_nats: float = 2.0
    #: m/s, below this no slip is computed (standstill and creeping)
    min_speed_m_s: float = 3.0
    #: radius calibration: a wheel's |mu| below this (cruise at any speed, gentle grades); its
    #: small-slip prediction mu / C0 is taken out of the ratio, and a sample counts the less
    #: the larger that prediction (its error is the tyre stiffness's)
    calib_max_mu: float = 0.10
    #: slip (ratio) at which a calibration sample counts half: the prediction's error scale
    calib_slip_half: float = 0.001
    calib_min_speed_m_s: float = 5.0
    #: a calibration sample whose ratio is further than this (plus 4 std of the ratio and of
    #: the wheel noise) from the present ratio is a slipping wheel, not a radius: not used
    calib_outlier: float = 0.003
    #: s, time constant of the radius-ratio averages
    calib_tau_s: float = 20.0
    #: class probability needed for status OK
    confidence_ok: float = 0.8
    #: and at most this probability on the classes two or more steps from it (a class one
    #: step off is an error of degree; two steps, DRY for SNOW, is a different road)
    far_class_max: float = 0.02
    #: s, excitation seen within this window keeps the estimate "excited"
    excitation_hold_s: float = 2.0
    #: nats: an update in the hold whose frames separate no two classes' best fits by this
    #: much could not have shown a change of road (every class fits them alike): the hold
    #: ends, the class waits for excitation of its own (a tenth of excitation_nats)
    hold_support_nats: float = 0.2
    #: windowed NIS of the force likelihood: samples and the mean above which the model misfits
    nis_window: int = 200
    nis_max: float = 4.0
    #: posterior mass in the two end cells of the grid above which theta rests on a limit
    edge_mass_max: float = 0.5
    #: s that a model misfit (nuisance or theta at a limit, NIS) keeps the status DEGRADED
    misfit_hold_s: float = 5.0
    #: s that every reference wheel may fail the gate (outside braking) before v restarts
    #: from them
    relock_s: float = 0.3
    #: s, smoothing of the wheels' accelerations (the spin-up torque J w' / r^2 of a drive force)
    wheel_accel_tau_s: float = 0.05
    #: s after a braking (or a brake pressure) before the drive-force offset is learned again
    brake_settle_s: float = 1.0
    #: s, time constant of the drive-force offset estimate (F_drv - m a)
    force_offset_tau_s: float = 10.0

    def __post_init__(self) -> None:
        if self.kind is not EstimatorKind.VEHICLE_EKF:
            raise ConfigError("estimator", "kind", f"expected vehicle_ekf, got {self.kind.value}")
        if self.grid_points < 8:
            raise ConfigError("estimator", "grid_points", "must be >= 8")
        if not 0.0 < self.confidence_ok < 1.0:
            raise ConfigError("estimator", "confidence_ok", "must be in (0, 1)")
        if not 0.0 < self.brake_front_share < 1.0:
            raise ConfigError("estimator", "brake_front_share", "must be in (0, 1)")
        for name in ("wheel_noise_var", "accel_noise_var", "mu_noise_std", "chi2_gate",
                     "calib_tau_s", "force_offset_tau_s", "theta_mix_per_s"):  # fmt: skip
            if not getattr(self, name) > 0:
                raise ConfigError("estimator", name, "must be > 0")

    @classmethod
    def from_mapping(cls, mapping: dict[str, object] | None, source: object) -> VehicleEkfConfig:
        return build(cls, dict(mapping or {}, kind="vehicle_ekf"), source, "estimator")


@dataclass
class VehicleInputs:
    """The newest value of each non-wheel input (None: not mapped or stale)."""

    accel_m_s2: float | None = None
    drive_force_n: float | None = None
    brake_pressed: bool | None = None
    brake_pressure: float | None = None


@dataclass
class WheelReadout:
    slip: float = 0.0
    mu: float = 0.0
    force_n: float = 0.0
    used: bool = False


@dataclass
class Counters:
    innovation_rejects: int = 0
    implausible_accel: int = 0
    brake_stuck: int = 0
    speed_relocks: int = 0  #: v restarted from the reference wheels after a gate lock-out
    surface_changes: int = 0  #: theta restarted: the frames said the road changed (change_nats)


class _ThetaGrid:
    """The joint posterior of theta and two nuisances on a grid (flattened, theta slowest):
    a slip offset ``delta`` of the measured axle against the reference (radius calibration
    residual) and a scale ``fscale`` of the tyre's slip stiffness (the slope, not the peak).
    Marginalising over them is what keeps theta honest: a slip that a 0.3 % radius error
    explains is no evidence about the road.

    The arithmetic is laid out for speed (a grid update is most of a car log's replay): what
    depends only on the nuisances (the slip speed, its square root and exponential, the
    bristle term) is computed once on the nuisance plane (``n_d * n_f`` cells) and broadcast
    over theta's rows, the per-cell passes write into buffers kept from update to update, and
    the road classes are the theta rows' contiguous runs (theta ascends, its class descends).
    Each cell's value is the same expression, evaluated in the same order, as on the full grid.
    """

    def __init__(
        self, theta_range: tuple[float, float], mu_s: float, cfg: VehicleEkfConfig
    ) -> None:
        n_t, n_d, n_f = cfg.grid_points, cfg.slip_offset_points, cfg.stiffness_points
        theta = np.geomspace(theta_range[0], theta_range[1], n_t)
        delta = np.linspace(-3.0, 3.0, n_d) * cfg.slip_offset_std
        fscale = np.geomspace(1.0 / cfg.stiffness_ratio, cfg.stiffness_ratio, n_f)
        self.shape = (n_t, n_d, n_f)
        self.theta_axis = theta
        self.theta = np.repeat(theta, n_d * n_f)
        self.delta = np.tile(np.repeat(delta, n_f), n_t)
        self.fscale = np.tile(fscale, n_t * n_d)
        #: one theta row's nuisance plane (delta slower than fscale, as in the flat grid)
        self.delta_plane = np.repeat(delta, n_f)
        self.fscale_plane = np.tile(fscale, n_d)
        self._theta_column = theta.reshape(n_t, 1)
        prior_d = np.exp(-0.5 * (delta / cfg.slip_offset_std) ** 2)
        prior_f = np.exp(-0.5 * (np.log(fscale) / math.log(cfg.stiffness_prior_ratio)) ** 2)
        prior_f /= prior_f.sum()
        self.classes = np.array([classify_theta(t, mu_s).value for t in theta])
        # theta's prior: every road class equally likely, log-uniform within a class (a grid
        # log-uniform over theta would give ice, the widest band in log theta, 37 % up front)
        prior_t = np.zeros(n_t)
        for code in set(self.classes.tolist()):
            members = self.classes == code
            prior_t[members] = 1.0 / members.sum()
        prior_t /= prior_t.sum()
        prior = np.outer(prior_t, np.outer(prior_d / prior_d.sum(), prior_f))
        self.prior = prior.ravel()
        #: the prior's marginals of theta (n_t) and of the nuisances (n_d * n_f)
        self.prior_theta = self.prior.reshape(n_t, -1).sum(axis=1)
        self.prior_nuisance = self.prior.reshape(n_t, -1).sum(axis=0)
        #: each road class's theta rows (RoadClass order; an empty slice for a class that the
        #: profile's theta range does not reach)
        self.class_rows = tuple((c, _rows_of(self.classes, c.value)) for c in RoadClass)
        self.theta_list: list[float] = theta.tolist()
        self.prior_theta_list: list[float] = self.prior_theta.tolist()
        self.weights = self.prior.copy()
        self.nis: list[float] = []
        rows = (n_t, n_d * n_f)
        self._denom = np.empty(rows)
        self._mu_pred = np.empty(rows)
        self._r = np.empty(rows)
        self._loglik = np.empty(rows)
        self._work = np.empty(rows)
        self._mix_left = np.empty((n_t, 2))
        self._mix_left[:, 0] = self.prior_theta
        self._mix_right = np.empty((2, n_d * n_f))

    def rows(self, road_class: RoadClass) -> slice:
        """The theta rows of ``road_class``."""
        return self.class_rows[_CLASS_INDEX[road_class]][1]

    def likelihood(
        self, v_r_meas: float, v_w: float, mu_meas: float, var_vr: float, tyre: TyreParams,
        mu_noise_var: float,
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:  # fmt: skip
        """``(loglik, mu_pred, r)`` of the averaged frame on every cell, each ``(n_t, n_d *
        n_f)``: the LuGre steady state ``mu_pred`` of eq. (6) at the slip speed ``v_r_meas``
        less the cell's slip offset, its variance ``r`` (force noise plus the slip noise
        ``var_vr`` through the slope) and ``-(mu_meas - mu_pred)^2 / (2 r)``. The arrays are
        buffers that the next call overwrites."""
        speed = abs(v_w)
        # the slip offset delta is part of the measured slip: true v_r = v_r,meas - delta |v_w|
        v_r = v_r_meas - self.delta_plane * speed
        a = np.sqrt(v_r * v_r + tyre.abs_eps_m_s**2)
        g = tyre.mu_c + (tyre.mu_s - tyre.mu_c) * np.exp(-np.sqrt(a / tyre.v_s))
        # the stiffness nuisance f scales the slope sigma0 L / kappa at zero slip, not the peak
        bristle = tyre.kappa * speed / (tyre.L * self.fscale_plane)
        # denom = theta sigma0 a / g + bristle (theta's rows times the nuisance plane)
        denom = np.multiply(self._theta_column, tyre.sigma0 * a / g, out=self._denom)
        denom += bristle
        mu_pred = np.divide(tyre.sigma0 * v_r, denom, out=self._mu_pred)
        mu_pred += tyre.sigma2 * v_r
        # d mu / d v_r at fixed v_w: sigma0 bristle / denom^2
        dmu = np.multiply(denom, denom, out=self._r)
        np.divide(tyre.sigma0 * bristle, dmu, out=dmu)
        r = np.square(dmu, out=dmu)
        r *= var_vr
        r += mu_noise_var
        loglik = np.subtract(mu_meas, mu_pred, out=self._loglik)
        np.square(loglik, out=loglik)
        loglik *= -0.5
        loglik /= r
        return loglik, mu_pred, r

    def posterior(
        self,
        w: np.ndarray,
        loglik: np.ndarray,
        weight: float,
        ruled_out: np.ndarray | None,
    ) -> np.ndarray:
        """The normalised ``w * exp(weight * loglik)`` (a new array; ``loglik`` is consumed),
        its rows ``ruled_out`` (theta rows, boolean, or None) times ``exp(-20)``. Computed as
        ``w * exp(weight * (loglik - max))``; where that underflows (every cell that the
        weights keep has a likelihood 700 nats below the best), in logarithms."""
        tempered = np.subtract(loglik, float(loglik.max()), out=loglik)
        tempered *= weight
        if ruled_out is not None:
            tempered[ruled_out] -= 20.0
        new = np.exp(tempered)
        new *= w.reshape(new.shape)
        total = float(new.sum())
        if not total > 1e-250:
            post = np.log(np.maximum(w, 1e-300)).reshape(new.shape)
            post += tempered
            post -= post.max()
            new = np.exp(post)
            total = float(new.sum())
        new /= total
        return cast(np.ndarray, new.ravel())

    def mixed(self, mix_theta: float, mix_nuisance: float) -> np.ndarray:
        """The weights after theta's and the nuisances' random walks: each part is mixed with
        its own prior, the other part's marginal kept (a new array)."""
        # w_t = (1 - m_t) w + m_t prior_t (x) colsum(w); then
        # (1 - m_n) w_t + m_n rowsum(w_t) (x) prior_n, with rowsum(w_t) from the marginals:
        # one rank-2 product and one scaled copy of w
        n_t = self.shape[0]
        w = self.weights.reshape(n_t, -1)
        keep_t, keep_n = 1.0 - mix_theta, 1.0 - mix_nuisance
        left, right = self._mix_left, self._mix_right  # [prior_t, rows_t], [cols, prior_n]
        rows_t = np.multiply(w.sum(axis=1), keep_t, out=left[:, 1])
        rows_t += self.prior_theta * (mix_theta * float(w.sum()))
        np.multiply(w.sum(axis=0), mix_theta * keep_n, out=right[0])
        np.multiply(self.prior_nuisance, mix_nuisance, out=right[1])
        mixed = np.matmul(left, right)
        mixed += np.multiply(w, keep_t * keep_n, out=self._work)
        return cast(np.ndarray, mixed.ravel())

    def change_llr(self, loglik: np.ndarray) -> float:
        """log p(frame | the road changed just now) - log p(frame | it did not): the
        predictive of theta's prior (every class alike) with the nuisances' posterior, against
        the posterior's predictive."""
        lik = np.subtract(loglik, float(loglik.max()), out=self._work)
        np.exp(lik, out=lik)
        # fresh() . lik = prior_t . (lik @ colsum(w)), without the outer product
        n_t = self.shape[0]
        nuisance = self.weights.reshape(n_t, -1).sum(axis=0)
        p_change = float(np.dot(self.prior_theta, np.matmul(lik, nuisance)))
        p_same = float(np.dot(self.weights, lik.ravel()))
        return math.log(max(p_change, 1e-300)) - math.log(max(p_same, 1e-300))

    def fresh(self) -> np.ndarray:
        """The weights of a road that just changed: theta's prior times the nuisances'
        present marginal."""
        n_t = self.shape[0]
        return cast(
            np.ndarray,
            np.outer(self.prior_theta, self.weights.reshape(n_t, -1).sum(axis=0)).ravel(),
        )

    def theta_marginal(self) -> np.ndarray:
        return cast(np.ndarray, self.weights.reshape(self.shape[0], -1).sum(axis=1))


#: position of each road class in :attr:`_ThetaGrid.class_rows`
_CLASS_INDEX = {c: k for k, c in enumerate(RoadClass)}


def _rows_of(classes: np.ndarray, code: int) -> slice:
    """The rows whose class is ``code`` as a slice: theta ascends and mu_max = mu_s / theta
    descends, so each class is one run of rows."""
    rows = np.flatnonzero(classes == code)
    if rows.size == 0:
        return slice(0, 0)
    first, last = int(rows[0]), int(rows[-1])
    if last - first + 1 != rows.size:
        raise ValueError(f"road class {code} is not one run of the theta grid")
    return slice(first, last + 1)


class _Posterior:
    """The read-outs of one posterior, computed together once per grid update (the status of
    every output tick asks for them) from theta's marginal and each theta row's best cell."""

    def __init__(self, grid: _ThetaGrid, cfg: VehicleEkfConfig) -> None:
        #: the posterior these read-outs are of (never changed in place: a new array each time)
        self.weights = grid.weights
        n_t = grid.shape[0]
        w = grid.weights.reshape(n_t, -1)
        marginal: list[float] = w.sum(axis=1).tolist()
        best: list[float] = w.max(axis=1).tolist()
        thetas = grid.theta_list
        mean = 0.0
        for p, t in zip(marginal, thetas, strict=True):
            mean += p * t
        var = 0.0
        for p, t in zip(marginal, thetas, strict=True):
            var += p * (t - mean) * (t - mean)
        #: posterior mean and standard deviation of theta
        self.theta = mean
        self.theta_std = math.sqrt(max(var, 0.0))
        # Probability of each road class from the best cell of the class (the profile over
        # the nuisances and theta within the class, normalised over the classes). Summing the
        # cells instead would let the class with the most cells that fit (a flat, slippery
        # curve fits a small slip for many slip offsets and stiffnesses) win on volume alone
        # when the data cannot tell the classes apart.
        per_class = {c: max(best[rows], default=0.0) for c, rows in grid.class_rows}
        total = sum(per_class.values()) or 1.0
        self.probabilities = {c: v / total for c, v in per_class.items()}
        road_class = RoadClass.DRY
        confidence = -1.0
        for c, prob in self.probabilities.items():
            if prob > confidence:  # the first of equals, as max() over the classes
                road_class, confidence = c, prob
        self.road_class = road_class
        self.confidence = confidence
        #: the probability of the classes two or more steps from the reported one
        self.far_probability = sum(
            p for c, p in self.probabilities.items() if abs(c.value - road_class.value) >= 2
        )
        # theta's posterior mean within the most probable class
        rows = grid.rows(road_class)
        mass = 0.0
        moment = 0.0
        for p, t in zip(marginal[rows], thetas[rows], strict=True):
            mass += p
            moment += p * t
        self.theta_of_class = moment / mass if mass > 0.0 else mean
        # theta rests on a limit of the profile's range: the data want it beyond
        prior = grid.prior_theta_list
        limit = cfg.edge_mass_max
        low, high = marginal[0] + marginal[1], marginal[-2] + marginal[-1]
        self.at_limit = (low > limit and low > 3.0 * (prior[0] + prior[1])) or (
            high > limit and high > 3.0 * (prior[-2] + prior[-1])
        )
        # The best explanation of the reported class needs the tyre stiffness or the slip
        # offset at the end of its range: the profile's tyre does not describe this car (or a
        # force or radius is off by more than the ranges allow), so no road class can be
        # claimed from it. The best cell, not the class's marginal: after the random walk of
        # theta the class's cells also carry the nuisances that other classes needed (a dry
        # road with a soft tyre looks like ice with a stiff one at moderate slip).
        _, n_d, n_f = grid.shape
        block = grid.weights.reshape(grid.shape)[rows]
        cell = int(np.argmax(block)) % (n_d * n_f)
        d, f = cell // n_f, cell % n_f
        self.nuisance_at_limit = d in (0, n_d - 1) or f in (0, n_f - 1)


class VehicleEstimator:
    """Speed, radius ratios and theta of a car from its wheel speeds, acceleration, brake, force.

    ``step(t_s, wheels, inputs)`` with the wheel speeds of one frame (m/s at the circumference
    as the ABS reports them, by :class:`Wheel`; a missing or dropped wheel is absent).
    Read-outs: ``v_m_s``, ``theta`` (posterior mean), ``road_class``, ``confidence``,
    ``excited``, ``model_fits``, ``at_limit``, per-wheel ``wheels``, ``radius_ratio``.
    """

    def __init__(self, profile: VehicleProfile, config: VehicleEkfConfig | None = None) -> None:
        self.profile = profile
        self.config = config = config or VehicleEkfConfig()
        driven = profile.driven_wheels()
        undriven = tuple(w for w in Wheel if w not in driven)
        self.reference_wheels = undriven or tuple(Wheel)
        self.driven_wheels = driven
        self.c0 = profile.tyre.slip_stiffness
        self._grid = _ThetaGrid(profile.theta_range, profile.tyre.mu_s, config)
        self.counters = Counters()
        self.reset()

    # ------------------------------------------------------------------ state
    def reset(self) -> None:
        self.t_s: float | None = None
        self.v_m_s = 0.0
        self.bias_m_s2 = 0.0
        self.P = [[25.0, 0.0], [0.0, 0.25]]  # (m/s)^2, (m/s^2)^2
        self.radius_ratio = dict.fromkeys(Wheel, 1.0)
        self.radius_var = dict.fromkeys(Wheel, 1e-4)
        self.calibrated_s = 0.0
        self.wheels = {w: WheelReadout() for w in Wheel}
        self.force_offset_n = 0.0
        #: m/s^2, smoothed derivative of each wheel's circumferential speed
        self.wheel_accel_m_s2 = dict.fromkeys(Wheel, 0.0)
        self._last_wheels: dict[Wheel, float] = {}
        self.force_n = 0.0
        self.accel_est_m_s2 = 0.0
        self.last_excited_s: float | None = None
        #: the most probable class right after the last exciting update
        self.excited_class: RoadClass | None = None
        self.braking = False
        self._stuck_since: float | None = None
        self._locked_out_since: float | None = None
        self._last_braking_s: float | None = None
        self._last_pressed: bool | None = None
        self._smooth: list[float] | None = None  # smoothed (slip, mu) of the measured axle
        self._change_cusum = 0.0  #: nats, evidence of a surface change (_surface_changed)
        #: (t, slip, mu) of the recent frames that the averages did not agree with
        self._unsteady: list[tuple[float, float, float]] = []
        self._theta_dt = 0.0  # s since the last grid update
        #: s, the first frame since the last grid update that the grid has not tested (a
        #: transient outside the averages, a speed in doubt); None: every frame is tested
        self._untested_since: float | None = None
        #: an update in the excitation hold fitted every class alike (hold_support_nats)
        self._hold_ended = False
        #: s, the last grid update whose averaged friction used proves a dry road model-free
        #: (:meth:`class_settled`); None: none since the hold or the road last changed
        self._dry_proven_s: float | None = None
        self.brake_signal_ok = True
        self.accel_ok = True
        self._started = False
        #: wheels whose speed failed the chi-square gate in the last step
        self.rejected_wheels: list[Wheel] = []
        self._memo_values: dict[str, Any] = {}
        self._post: _Posterior | None = None
        grid = self._grid
        grid.weights = grid.prior.copy()
        grid.nis.clear()

    def restart_keeping_road(self) -> None:
        """After a long gap: speed and bias start over; theta's posterior and the radius
        ratios are kept (the road and the tyres did not change with the gap)."""
        weights, ratios, variances = (
            self._grid.weights,
            self.radius_ratio,
            self.radius_var,
        )
        nis, calibrated_s = list(self._grid.nis), self.calibrated_s
        self.reset()
        self._grid.weights, self.radius_ratio, self.radius_var = (
            weights,
            ratios,
            variances,
        )
        # the calibration's age too: restarted at 0 its running mean would take the next
        # sample whole (the shared recording restarts at each of its 0.1-0.7 s gaps)
        self.calibrated_s = calibrated_s
        self._grid.nis = nis
        self._memo_values = {}

    # ------------------------------------------------------------------ read-outs
    def _memo(self, key: str, compute: Callable[[], _T]) -> _T:
        """Read-outs are computed once per posterior (the status of every output tick asks).

        They depend on the grid's weights only, and the weights are replaced by a new array
        whenever they change, never changed in place: the memo is kept while the weights are
        the same object (the memo holds a reference to them, so a new array cannot reuse the
        address), a few grid updates a second instead of every wheel-speed frame."""
        memo = self._memo_values
        weights = self._grid.weights
        if memo.get("weights") is not weights:
            memo.clear()
            memo["weights"] = weights
        if key not in memo:
            memo[key] = compute()
        return cast(_T, memo[key])

    def _posterior(self) -> _Posterior:
        """The read-outs of the present posterior (kept, like :meth:`_memo`, while the weights
        are the same array; an attribute rather than the memo: every output tick asks 8 times)."""
        post = self._post
        weights = self._grid.weights
        if post is None or post.weights is not weights:
            post = self._post = _Posterior(self._grid, self.config)
        return post

    @property
    def theta(self) -> float:
        return self._posterior().theta

    @property
    def theta_std(self) -> float:
        return self._posterior().theta_std

    def class_probabilities(self) -> dict[RoadClass, float]:
        return self._posterior().probabilities

    @property
    def theta_of_class(self) -> float:
        """Posterior mean of theta within the most probable class (what is reported with that
        class, so that mu_s / theta and the class agree)."""
        return self._posterior().theta_of_class

    @property
    def slip_offset(self) -> float:
        """Posterior mean of the measured axle's slip offset (radius calibration residual)."""
        return float(np.dot(self._grid.weights, self._grid.delta))

    @property
    def road_class(self) -> RoadClass:
        return self._posterior().road_class

    @property
    def confidence(self) -> float:
        return self._posterior().confidence

    @property
    def far_probability(self) -> float:
        """Probability of the classes two or more steps from the reported class."""
        return self._posterior().far_probability

    def class_settled(self) -> bool:
        """The class is probable enough to be claimed: ``confidence_ok``, and the classes two
        or more steps away below ``far_class_max``."""
        cfg = self.config
        return self.confidence >= cfg.confidence_ok and self.far_probability <= cfg.far_class_max

    def dry_unproven(self) -> bool:
        """DRY is reported, but the friction used on the measured axle (averaged) has not
        reached the DRY band (``MU_DRY_MIN``) within the excitation hold: the excitation cannot
        tell DRY from WET (status LOW_EXCITATION). Below the band DRY is the tyre model's
        extrapolation, and the LuGre steady state ``1/mu = theta/g + 1/(f C0 s)`` is a
        hyperbola that approaches its asymptote ``g/theta`` slowly (at three times the slip
        where its initial slope meets mu_max it gives 75 % of it) while a real tyre's curve
        peaks: a Magic Formula tyre at its peak on a wet road of 0.7 read as mu_max 0.9-1.1.
        The model reads a peaked tyre's mu_max high, never low, so a claim of a lower class
        keeps its meaning (the truth's class or the one above it); only DRY needs this."""
        if self.road_class is not RoadClass.DRY:
            return False
        proven, t = self._dry_proven_s, self.t_s
        return proven is None or t is None or t - proven > self.config.excitation_hold_s

    def excited(self, t_s: float) -> bool:
        """Excitation within ``excitation_hold_s`` that supports the class reported now: the
        class the posterior gave right after the last exciting update. The frames of the hold
        (cruise after a braking) cannot move the class under the excitation's name; a class
        that they favour waits for excitation of its own."""
        cfg = self.config
        last = self.last_excited_s
        if last is None or t_s - last > cfg.excitation_hold_s or self._hold_ended:
            return False
        if self._change_cusum > cfg.change_suspect_share * cfg.change_nats:
            return False  # the latest updates say the road may have changed under the class
        return self.excited_class is None or self.road_class is self.excited_class

    def evidence_stale(self) -> bool:
        """Frames have arrived that the grid has not tested against the class (a transient
        that the averages do not agree with, a speed in doubt while every reference wheel fails
        its gate): the class rests on evidence older than the data, and a road that changed
        with those frames would still be reported (the status leaves OK until they are tested)."""
        return self._untested_since is not None

    @property
    def model_fits(self) -> bool:
        return self._memo("model_fits", self._model_fits)

    def _model_fits(self) -> bool:
        nis = self._grid.nis
        if len(nis) < self.config.nis_window // 4:
            return True
        return sum(nis) / len(nis) <= self.config.nis_max

    @property
    def nis_mean(self) -> float:
        return self._memo("nis_mean", self._nis_mean)

    def _nis_mean(self) -> float:
        nis = self._grid.nis
        return sum(nis) / len(nis) if nis else 0.0

    @property
    def at_limit(self) -> bool:
        """Theta rests on a limit of the profile's range: the data want it beyond."""
        return self._posterior().at_limit

    @property
    def nuisance_at_limit(self) -> bool:
        """The best explanation of the reported class needs the tyre stiffness or the slip
        offset at the end of its range (:class:`_Posterior`)."""
        return self._posterior().nuisance_at_limit

    # ------------------------------------------------------------------ step
    def step(self, t_s: float, wheels: dict[Wheel, float], inputs: VehicleInputs) -> None:
        """One wheel-speed frame at ``t_s`` (s)."""
        if not math.isfinite(t_s):
            raise InvalidInputError(f"t_s = {t_s} is not finite")
        for wheel, speed in wheels.items():
            if not math.isfinite(speed):
                raise InvalidInputError(f"{wheel.name} speed {speed} is not finite")
        cfg = self.config
        profile = self.profile
        self.rejected_wheels = []
        accel = inputs.accel_m_s2
        if accel is not None and not math.isfinite(accel):
            accel = None
        if not self._started:
            ref = [wheels[w] for w in self.reference_wheels if w in wheels] or list(wheels.values())
            if not ref:
                return
            self.v_m_s = sum(ref) / len(ref)
            self.t_s = t_s
            self._started = True
            return
        assert self.t_s is not None
        dt = t_s - self.t_s
        if dt < 0:
            raise InvalidInputError(f"t_s = {t_s} before the estimate's {self.t_s}")
        # ---- plausibility of the accelerometer against the wheels (item 9)
        a_used = accel
        if accel is not None and dt > 0 and abs(accel - self.bias_m_s2 - self.accel_est_m_s2) > 6.0:
            self.counters.implausible_accel += 1
            self.accel_ok = False
            a_used = None
        elif accel is not None:
            self.accel_ok = True
        self._predict(dt, a_used)
        self.t_s = t_s
        # ---- forces on the wheels
        self._wheel_accel(wheels, dt)
        total_force = self._total_force(a_used, inputs, dt)
        self.force_n = total_force
        self._brake_state(t_s, total_force, inputs)
        share = self._force_shares(total_force)
        a_true = self.accel_est_m_s2
        for wheel in _WHEELS:
            readout = self.wheels[wheel]
            load = max(
                profile.normal_load_n_at(wheel, a_true),
                0.2 * profile.static_normal_load_n(wheel),
            )
            readout.force_n = share[wheel]
            readout.mu = share[wheel] / load
            readout.used = False
        # ---- speed: the reference wheels, chi-square gated
        present = [w for w in self.reference_wheels if w in wheels]
        for wheel in present:
            self._update_speed(wheel, wheels[wheel])
        self._gate_lockout(t_s, wheels, present)
        v = self.v_m_s
        for wheel, speed in wheels.items():
            circ = self.radius_ratio[wheel] * speed
            self.wheels[wheel].slip = (circ - v) / max(abs(v), abs(circ), 0.1)
        # ---- radius calibration at small force (cruise, coasting)
        gentle = all(abs(r.mu) < cfg.calib_max_mu for r in self.wheels.values())
        if not self.braking and gentle and v > cfg.calib_min_speed_m_s and dt > 0:
            self._calibrate(wheels, dt)
        # ---- theta: not while every reference wheel fails the speed gate outside a braking
        # (the speed, and with it every slip, is in doubt until the relock: after an ABS
        # braking on the foreign car the accelerometer's scale error had carried v 1-3 % off,
        # and the driven wheels' apparent slip at small force read as ICE with OK on a wet
        # road; in a braking the slips are large and the updates stay: ice is found there)
        doubt = not self.braking and bool(present)
        doubt = doubt and all(w in self.rejected_wheels for w in present)
        if v >= cfg.min_speed_m_s and not doubt:
            self._update_theta(wheels, dt)
        elif doubt and self._untested_since is None:
            self._untested_since = t_s

    # ------------------------------------------------------------------ parts
    def _predict(self, dt: float, accel: float | None) -> None:
        cfg = self.config
        P = self.P
        if accel is None:  # no accelerometer: v is a random walk driven by the wheels
            q_v = 4.0 * dt
            self.accel_est_m_s2 *= math.exp(-dt)
            P[0][0] += q_v
            P[1][1] += cfg.q_bias * dt
            return
        self.v_m_s += (accel - self.bias_m_s2) * dt
        self.accel_est_m_s2 = accel - self.bias_m_s2
        # Phi = [[1, -dt], [0, 1]]
        p00, p01, p11 = P[0][0], P[0][1], P[1][1]
        n00 = p00 - 2 * dt * p01 + dt * dt * p11 + cfg.accel_noise_var * dt * dt + 1e-4 * dt
        n01 = p01 - dt * p11
        n11 = p11 + cfg.q_bias * dt
        self.P = [[n00, n01], [n01, n11]]

    def _update_speed(self, wheel: Wheel, speed: float) -> None:
        cfg = self.config
        k = self.radius_ratio[wheel]
        mu = self.wheels[wheel].mu
        s_pred = mu / self.c0  # small-slip prediction of this wheel's slip
        h = self.v_m_s * (1.0 + s_pred)
        y = k * speed
        e = y - h
        slip_var = (cfg.slip_model_rel * s_pred * self.v_m_s) ** 2
        if self.braking:  # every wheel is braked: the accelerometer bridges, the wheels only pull
            slip_var += (cfg.braked_reference_slip_std * self.v_m_s) ** 2
        r = cfg.wheel_noise_var * k * k + self.radius_var[wheel] * speed * speed + slip_var
        P = self.P
        hv = 1.0 + s_pred
        s = hv * hv * P[0][0] + r
        if e * e / s > cfg.chi2_gate:
            self.counters.innovation_rejects += 1
            self.rejected_wheels.append(wheel)
            return
        k0 = P[0][0] * hv / s
        # while every wheel is braked their slip grows with the braking (ABS: 5-15 %); the
        # wheels then say little about the accelerometer's bias + grade, and taking their
        # drift as bias would carry the braking slip into v after the braking (a suboptimal
        # gain K = [k0, 0]: the Joseph form below keeps P right for any gain)
        k1 = 0.0 if self.braking else P[0][1] * hv / s
        self.v_m_s += k0 * e
        self.bias_m_s2 += k1 * e  # b is seen only through P01 (v' = a_x - b makes it < 0)
        # Joseph form for H = [hv, 0]: P = (I - K H) P (I - K H)^T + K r K^T
        a00, a01, a10, a11 = 1 - k0 * hv, 0.0, -k1 * hv, 1.0
        p00, p01, p11 = P[0][0], P[0][1], P[1][1]
        t00 = a00 * p00 + a01 * p01
        t01 = a00 * p01 + a01 * p11
        t10 = a10 * p00 + a11 * p01
        t11 = a10 * p01 + a11 * p11
        n00 = t00 * a00 + t01 * a01 + k0 * k0 * r
        n01 = t00 * a10 + t01 * a11 + k0 * k1 * r
        n11 = t10 * a10 + t11 * a11 + k1 * k1 * r
        self.P = [[n00, n01], [n01, n11]]

    def _gate_lockout(self, t_s: float, wheels: dict[Wheel, float], present: list[Wheel]) -> None:
        """A speed estimate that drifted beyond the gate (the accelerometer bridging a long ABS
        braking on ice, its bias off) would reject every reference wheel from then on and drift
        further: once every present reference wheel has been rejected for ``relock_s`` outside
        a braking, and they agree with each other, v restarts from them (counted)."""
        cfg = self.config
        if not present or len([w for w in present if w in self.rejected_wheels]) < len(present):
            self._locked_out_since = None
            return
        if self.braking:
            return
        if self._locked_out_since is None:
            self._locked_out_since = t_s
            return
        speeds = [self.radius_ratio[w] * wheels[w] for w in present]
        mean = sum(speeds) / len(speeds)
        agree = max(speeds) - min(speeds) <= 0.02 * max(abs(mean), 1.0)
        if t_s - self._locked_out_since >= cfg.relock_s and agree:
            self.v_m_s = mean
            self.P = [[cfg.wheel_noise_var * 4.0, 0.0], [0.0, self.P[1][1] + 0.05]]
            self.counters.speed_relocks += 1
            self._locked_out_since = None

    def _wheel_accel(self, wheels: dict[Wheel, float], dt: float) -> None:
        """Each wheel's circumferential acceleration, smoothed over ``wheel_accel_tau_s`` (for
        the torque that spins the wheel up, J w' / r^2, between a drive force and the tyre)."""
        last = self._last_wheels
        if dt > 0:
            alpha = min(1.0, dt / self.config.wheel_accel_tau_s)
            for wheel, speed in wheels.items():
                if wheel in last:
                    rate = (speed - last[wheel]) / dt
                    old = self.wheel_accel_m_s2[wheel]
                    self.wheel_accel_m_s2[wheel] = old + alpha * (rate - old)
        self._last_wheels = dict(wheels)

    def _total_force(self, accel: float | None, inputs: VehicleInputs, dt: float) -> float:
        """Net longitudinal tyre force of all wheels, N (positive drives)."""
        cfg = self.config
        p = self.profile
        v = self.v_m_s
        if accel is None:
            return 0.0
        resist = 0.5 * p.air_density_kg_m3 * p.drag_area_m2 * v * abs(v)
        if v > 0.5:
            resist += p.rolling_resistance * p.mass_kg * GRAVITY_M_S2
        force_ma = p.mass_kg * (accel - cfg.accel_bias_m_s2) + resist
        drive = inputs.drive_force_n
        if drive is None or not math.isfinite(drive):
            return force_ma
        # F_drv is the force the engine puts at the wheels; the tyres get it less what spins the
        # driven wheels up, sum J w_i' / r_i^2 (a flaring wheel on ice: hundreds of N)
        spin = sum(
            p.wheel_inertia_kg_m2 * self.wheel_accel_m_s2[w] / p.wheel_radius(w) ** 2
            for w in self.driven_wheels
        )
        tyre_drv = drive - spin
        # F_drv and m a both measure the driven axle's force while the engine drives and no
        # brake acts (the brake's pressure decays after the pedal: F_drv 0 then is no offset)
        last_brake = self._last_braking_s
        quiet = last_brake is None or (self.t_s or 0.0) - last_brake > cfg.brake_settle_s
        if not self.braking and quiet and drive > 0.0:
            alpha = min(1.0, dt / cfg.force_offset_tau_s)
            self.force_offset_n += alpha * ((tyre_drv - force_ma) - self.force_offset_n)
        if not self.braking:
            return tyre_drv - self.force_offset_n
        return force_ma

    def _brake_state(self, t_s: float, force: float, inputs: VehicleInputs) -> None:
        """Which wheels carry the braking force. The pedal switch is not the whole story: ACC,
        AEB and ESP brake without it, so a deceleration beyond what the engine and drag give
        (``engine_brake_max_m_s2``) is a service braking whatever the pedal says. A pedal
        reported pressed while the car clearly accelerates for ``stuck_after_s`` is a stuck
        signal: counted, ignored until it changes, status DEGRADED."""
        cfg = self.config
        pressed = inputs.brake_pressed
        decel = -force / self.profile.mass_kg
        if pressed is not None and pressed != self._last_pressed:
            self._last_pressed = pressed
            self.brake_signal_ok = True  # it moved: trust it again
            self._stuck_since = None
        if pressed and decel < -cfg.stuck_accel_m_s2 and self.brake_signal_ok:
            if self._stuck_since is None:
                self._stuck_since = t_s
            if t_s - self._stuck_since >= cfg.stuck_after_s:
                self.brake_signal_ok = False
                self.counters.brake_stuck += 1
        elif not pressed:
            self._stuck_since = None
        pedal = bool(pressed) and self.brake_signal_ok
        self.braking = (pedal and force < 0) or decel > cfg.engine_brake_max_m_s2
        if self.braking or (inputs.brake_pressure or 0.0) > 0.0:
            self._last_braking_s = t_s

    def _force_shares(self, force: float) -> dict[Wheel, float]:
        shares = dict.fromkeys(_WHEELS, 0.0)
        if self.braking:
            front = self.config.brake_front_share
            for w in _WHEELS:
                shares[w] = force * (front if w.axle.value == "front" else 1 - front) / 2.0
            return shares
        driven = self.driven_wheels
        for w in driven:
            shares[w] = force / len(driven)
        return shares

    def _calibrate(self, wheels: dict[Wheel, float], dt: float) -> None:
        cfg = self.config
        ref = [wheels[w] for w in self.reference_wheels if w in wheels]
        if len(ref) < len(self.reference_wheels) or any(s <= 0 for s in wheels.values()):
            return
        # k_i w_i = v (1 + s_i): the ratio a wheel needs is w_ref (1 + s_i) / ((1 + s_ref) w_i),
        # with the small-slip predictions s = mu / C0 (a driven wheel at 100 km/h carries mu
        # 0.05-0.08 for the drag: 0.1-0.2 % of slip, the size of the residual that matters)
        s_ref = sum(self.wheels[w].mu for w in self.reference_wheels) / len(ref) / self.c0
        ref_speed = sum(ref) / len(ref) / (1.0 + s_ref)
        # a running mean until calib_tau_s of samples (from the first seconds on, not 20 s
        # late), then exponentially weighted
        base = min(1.0, dt / min(cfg.calib_tau_s, self.calibrated_s + dt))
        for wheel, speed in wheels.items():
            s_pred = self.wheels[wheel].mu / self.c0
            ratio = ref_speed * (1.0 + s_pred) / speed
            old = self.radius_ratio[wheel]
            # a sample far from the present ratio is a wheel slipping beyond the small-slip
            # prediction (traction control on ice at mu 0.1: 5-15 %), not a radius: on the
            # foreign car's ice patch such samples drew the front ratios 0.35 % low, and the
            # dry road after it read as negative slip under traction (ICE kept with OK)
            limit = cfg.calib_outlier + 4.0 * (
                math.sqrt(self.radius_var[wheel]) + math.sqrt(cfg.wheel_noise_var) / speed
            )
            if abs(ratio - old) > limit:
                continue
            alpha = base / (1.0 + (s_pred / cfg.calib_slip_half) ** 2)
            self.radius_ratio[wheel] = old + alpha * (ratio - old)
            self.radius_var[wheel] = max(
                (1 - alpha) * self.radius_var[wheel] + alpha * alpha * (ratio - old) ** 2,
                1e-7,
            )
        self.calibrated_s += dt

    def measured_axle(self) -> tuple[Wheel, ...]:
        """The wheels whose slip and force inform theta now: the driven axle, or the front
        axle while braking (it carries most of the brake force)."""
        if self.braking or len(self.driven_wheels) == 4:
            return (Wheel.FL, Wheel.FR)
        return self.driven_wheels

    def _new_steady_state(self, slip: float, mu: float, sm: list[float]) -> bool:
        """A frame outside the averages: either a transient (an ABS cycle, a step of force
        whose slip and force averages lag differently) or a new steady state that the averages
        take ``correlation_s`` x several to reach (a car leaving an ice patch under traction:
        the slip falls from 6 % to 0.4 % at once, and an average would keep the grid waiting
        0.6 s while the status still said OK on the old road). The frames of the last
        ``step_restart_s`` that agree with each other are the latter: the averages restart
        from their mean (in sm) and True; else False."""
        t = self.t_s or 0.0
        recent = self._unsteady
        recent.append((t, slip, mu))
        window = self.config.step_restart_s
        while recent and t - recent[0][0] > window:
            del recent[0]
        if len(recent) < 3 or t - recent[0][0] < 0.5 * window:
            return False
        slip_mean = sum(r[1] for r in recent) / len(recent)
        mu_mean = sum(r[2] for r in recent) / len(recent)
        if not all(_agrees(r[1], r[2], slip_mean, mu_mean) for r in recent):
            return False
        # a steady tyre force has the sign of the slip (beyond the slip offset's range): a
        # wheel spinning up while the brake still holds the car (slip > 0, mu < 0) is not one
        offset = 3.0 * self.config.slip_offset_std
        if slip_mean * mu_mean < 0.0 and abs(slip_mean) > offset:
            return False
        sm[0], sm[1] = slip_mean, mu_mean
        recent.clear()
        return True

    def _surface_changed(self, loglik: np.ndarray, dt: float) -> bool:
        """The road changed under the posterior: a CUSUM of the grid updates' log-likelihood
        ratio of "the road has just changed" (theta from its prior, the nuisances kept)
        against the posterior, leaking over ``change_window_s``, exceeds ``change_nats``. The
        posterior's own random walk (``theta_mix_per_s``) follows a change too, but only at
        the pace at which tempered evidence outweighs seconds of the old road: a car leaving
        an ice patch at mu 0.15 and 0.4 % slip (impossible on that ice) kept ICE with status
        OK for 0.5 s on the dry road. Normal driving stays far below (a cruise adds 0.02
        nats an update, which the leak holds near 0.1)."""
        cfg = self.config
        llr = self._grid.change_llr(loglik)
        leak = math.exp(-dt / cfg.change_window_s)
        self._change_cusum = max(0.0, self._change_cusum * leak + llr)
        if self._change_cusum <= cfg.change_nats:
            return False
        self._change_cusum = 0.0
        self.counters.surface_changes += 1
        return True

    def _reference_slip_var(self, speed: float) -> float:
        """(m/s)^2: while every wheel is braked the reference wheels slip too, and the slip of
        the measured axle is measured against them: their slip is only predicted (``mu / C0``
        with the profile's stiffness, ``slip_model_rel`` of it uncertain, as in the speed
        filter's R), and that uncertainty is the measured slip's. At an ABS slip of 10 % it is
        small; at a moderate braking (0.7 % of slip at mu 0.3) it is half the slip, and the
        frames no longer tell the classes apart by the curve's shape. Outside a braking the
        reference wheels roll free: 0."""
        if not self.braking:
            return 0.0
        refs = self.reference_wheels
        s_ref = sum(abs(self.wheels[w].mu) for w in refs) / len(refs) / self.c0
        return (self.config.slip_model_rel * s_ref * speed) ** 2

    def _contradicts_class(self, v_r: float, v_w: float, mu: float, n_wheels: int) -> bool:
        """A frame that the grid does not take (a transient outside the averages) tested alone
        against the reported class: True when the class's best cell fits it worse than the
        chi-square gate (``-2 log L > chi2_gate``) or another class's best cell fits it better by
        ``excitation_nats``. A slip ramp at the peak (traction control on ice) fits its class;
        the frames of a tyre meeting a new road (the slip of the old road at the force of the
        new one, or the reverse) fit it no more."""
        cfg = self.config
        grid = self._grid
        loglik, _, _ = grid.likelihood(
            v_r, v_w, mu, cfg.wheel_noise_var / n_wheels, self.profile.tyre, cfg.mu_noise_std**2
        )
        per_cell: list[float] = loglik.max(axis=1).tolist()
        per_class = [max(per_cell[rows], default=-math.inf) for _, rows in grid.class_rows]
        finite = [x for x in per_class if x > -math.inf]
        if finite and max(finite) - min(finite) < cfg.hold_support_nats:
            self._hold_ended = True  # it fits every class alike: a change would not show
            self._dry_proven_s = None
        reported = max(per_cell[grid.rows(self.road_class)], default=-math.inf)
        best = max(per_cell)
        return -2.0 * reported > cfg.chi2_gate or best - reported > cfg.excitation_nats

    def _update_theta(self, wheels: dict[Wheel, float], dt: float) -> None:
        cfg = self.config
        grid = self._grid
        axle = [w for w in self.measured_axle() if w in wheels]
        if not axle:
            return
        # frames near zero force are kept: they say nothing about theta but pin the slip offset
        # (the zero crossing of mu(slip)), without which a saturated slippery curve shifted by
        # the offset explains a braking as well as a dry road does
        mu_meas = sum(self.wheels[w].mu for w in axle) / len(axle)
        v = self.v_m_s
        v_w_now = sum(self.radius_ratio[w] * wheels[w] for w in axle) / len(axle)
        # The wheel-speed noise is white from frame to frame while the true slip and force are
        # smooth: average both over the residual correlation time before the likelihood.
        # Without it, errors in the slip (the regressor) favour the flat, saturated curves of a
        # slippery road (their likelihood is narrower for the same residual).
        alpha = min(1.0, max(dt, 1e-3) / cfg.correlation_s)
        # (the slip ratio is averaged, not the slip speed: at a steady force the ratio is
        # constant while the speed, and with it v_r, ramps; an average of v_r would lag)
        slip_now = (v_w_now - v) / max(abs(v_w_now), 0.1)
        sm = self._smooth
        if sm is None or dt > cfg.correlation_s:
            sm = [slip_now, mu_meas]
        else:
            sm[0] += alpha * (slip_now - sm[0])
            sm[1] += alpha * (mu_meas - sm[1])
        self._smooth = sm
        # In a transient (a step of force or slip) the two averages lag differently along the
        # nonlinear curve: such pairs are no sample of mu(slip); wait until the frame agrees
        # with the averages again
        steady = _agrees(slip_now, mu_meas, sm[0], sm[1])
        if not steady and not self._new_steady_state(slip_now, mu_meas, sm):
            self._theta_dt += dt
            if self._contradicts_class(slip_now * abs(v_w_now), v_w_now, mu_meas, len(axle)):
                if self._untested_since is None:
                    self._untested_since = self.t_s
            else:
                self._untested_since = None
            return
        if steady:
            self._unsteady.clear()
        # the grid is updated every theta_update_s with the averaged frames (the average is
        # over correlation_s, longer): same information, a fraction of the cost
        self._theta_dt += dt
        if self._theta_dt < cfg.theta_update_s:
            return
        dt, self._theta_dt = self._theta_dt, 0.0
        self._untested_since = None
        alpha = min(1.0, dt / cfg.correlation_s)
        # random walks: theta (the road) fast, the nuisances (the car) slowly
        grid.weights = grid.mixed(
            1.0 - math.exp(-cfg.theta_mix_per_s * dt),
            1.0 - math.exp(-cfg.nuisance_mix_per_s * dt),
        )
        v_w = v_w_now
        v_r_meas = sm[0] * abs(v_w)
        mu_meas = sm[1]
        # Only the white part of the slip noise enters R: the speed estimate's own error is
        # slow (seconds), a bias of v_r like the radius residual, and is the slip-offset
        # nuisance's to explain; counted per frame its variance (larger for the steep curve of
        # a dry road) would tilt every frame towards the flat curves of a slippery one
        var_vr = cfg.wheel_noise_var / len(axle) * alpha / (2.0 - alpha)
        var_vr += self._reference_slip_var(abs(v_w))
        # No -log(r)/2 term: r differs across the grid only through the slip noise, and that
        # normaliser is the errors-in-variables tilt again (a steep curve's wider predictive
        # costs it a little in every frame); with the slip averaged it is not information
        loglik, mu_pred, r = grid.likelihood(
            v_r_meas, v_w, mu_meas, var_vr, self.profile.tyre, cfg.mu_noise_std**2
        )
        w = grid.weights
        if self._surface_changed(loglik, dt):
            # a change point: theta starts over from its prior (the nuisances are the car's and
            # stay); the excitation seen on the old road supports no class on the new one
            grid.weights = w = grid.fresh()
            self.last_excited_s = None
            self.excited_class = None
            self._dry_proven_s = None
        # windowed NIS of the posterior predictive: does the model fit the data at all?
        mu_flat = mu_pred.ravel()
        mean = float(np.dot(w, mu_flat))
        deviation = np.subtract(mu_flat, mean, out=grid._work.ravel())
        spread = float(np.dot(w, np.square(deviation, out=deviation)))
        grid.nis.append((mu_meas - mean) ** 2 / (float(np.dot(w, r.ravel())) + spread))
        if len(grid.nis) > cfg.nis_window:
            del grid.nis[0]
        for wheel in axle:
            self.wheels[wheel].used = True
        # excitation: this frame alone tells some road classes apart, i.e. the best fit within
        # one class is worse than within another by ``excitation_nats`` (nuisances included)
        per_cell: list[float] = loglik.max(axis=1).tolist()
        per_class = [max(per_cell[rows], default=-math.inf) for _, rows in grid.class_rows]
        finite = [x for x in per_class if x > -np.inf]
        spread = max(finite) - min(finite) if finite else 0.0
        if spread > cfg.excitation_nats:
            self.last_excited_s = self.t_s
            self._hold_ended = False
        elif spread < cfg.hold_support_nats:
            self._hold_ended = True
            self._dry_proven_s = None
        if abs(mu_meas) >= MU_DRY_MIN:
            self._dry_proven_s = self.t_s
        # Residuals of neighbouring frames are correlated (tyre, road texture, driveline
        # oscillation, model error): at most one independent sample per ``correlation_s``, so
        # a frame's likelihood counts with weight dt / correlation_s (tempering); else a tiny
        # model error repeated at 80 Hz would become certainty
        # Model-free bound: the tyres have just transmitted |F| / (m g) on average, so the road
        # gives at least that (less the accelerometer noise): no lower mu_max is possible
        used = abs(self.force_n) / (self.profile.mass_kg * GRAVITY_M_S2) - cfg.mu_proof_margin
        ruled_out = self.profile.tyre.mu_s / grid.theta_axis < used if used > 0 else None
        grid.weights = grid.posterior(w, loglik, alpha, ruled_out)
        self._memo_values = {}
        if self.last_excited_s == self.t_s:
            self.excited_class = self.road_class


def _agrees(slip: float, mu: float, slip_ref: float, mu_ref: float) -> bool:
    """A frame's (slip, mu) is a sample of the steady state (slip_ref, mu_ref)."""
    return abs(mu - mu_ref) <= 0.02 + 0.1 * abs(mu_ref) and abs(slip - slip_ref) <= (
        0.003 + 0.2 * abs(slip_ref)
    )
