"""The vehicle estimator's claims rest on evidence that is fresh and sharp enough: a class is not
claimed while the classes two steps from it keep probability, frames that the grid has not
tested against the class (a transient) hold the claim back, and the excitation hold ends at an
update that every class fits alike (a change of road would not have shown)."""

from __future__ import annotations

import numpy as np
from drive_helpers import PROFILE

from roadest_can.experiments.car_drive import slip_for
from roadest_can.vehicle.estimator import VehicleEstimator, VehicleInputs
from roadest_can.vehicle.profile import GRAVITY_M_S2, Wheel
from roadest_can.vehicle.road_class import RoadClass


def _with_classes(est: VehicleEstimator, probs: dict[RoadClass, float]) -> None:
    """Put ``probs`` on the middle theta row of each class (the nuisances at their prior)."""
    grid = est._grid
    n_t = grid.shape[0]
    w = np.zeros((n_t, grid.prior_nuisance.size))
    for road_class, p in probs.items():
        rows = range(*grid.rows(road_class).indices(n_t))
        w[rows[len(rows) // 2]] = p * grid.prior_nuisance
    grid.weights = w.ravel() / w.sum()


def test_a_class_is_not_settled_while_a_class_two_steps_away_keeps_probability() -> None:
    """SNOW at 0.81 beside DRY at 0.19 passes confidence_ok (0.8) but is no claim: the car may
    be on a dry road (a braking at mu 0.3 on dry asphalt was OK SNOW on the foreign car). Beside
    WET (one step) the same 0.81 is settled."""
    est = VehicleEstimator(PROFILE)
    _with_classes(est, {RoadClass.SNOW: 0.81, RoadClass.DRY: 0.19})
    assert est.road_class is RoadClass.SNOW
    assert est.confidence >= est.config.confidence_ok
    assert est.far_probability > est.config.far_class_max
    assert not est.class_settled()
    _with_classes(est, {RoadClass.SNOW: 0.81, RoadClass.WET: 0.19})
    assert est.far_probability < 1e-9
    assert est.class_settled()


def _steady(
    est: VehicleEstimator, t0: float, t1: float, slip: float, accel: float, v0: float = 20.0
) -> float:
    """Front-wheel drive from ``v0`` at ``accel`` (the wheels follow), the front wheels
    ``slip`` ahead of the rear."""
    t, v = t0, v0
    while t < t1:
        front = v * (1.0 + slip)
        wheels = {Wheel.FL: front, Wheel.FR: front, Wheel.RL: v, Wheel.RR: v}
        est.step(t, wheels, VehicleInputs(accel_m_s2=accel, brake_pressed=False))
        t += 0.0125
        v += accel * 0.0125
    return t


def test_the_hold_ends_at_frames_that_fit_every_class_and_transients_are_stale() -> None:
    """Near-zero slip at a small force fits every class alike: the hold that excitation gave
    ends there (a road that changed with those frames would not show). A frame far from the
    averages that the class cannot explain (the slip of a dry road at the force of ice) is
    untested evidence: stale until the grid takes it."""
    est = VehicleEstimator(PROFILE)
    t = _steady(est, 0.0, 3.0, 0.0, 0.0)
    # ice: traction control holds 8 % of slip at mu 0.09 (mu_max 0.1)
    t = _steady(est, t, 6.0, 0.08, 0.09 * 9.81 * PROFILE.front_load_share)
    assert est.road_class is RoadClass.ICE
    assert est.last_excited_s is not None and t - est.last_excited_s < 0.2
    assert est.excited(t) and not est.evidence_stale()
    # a step to 0.1 % of slip at mu 0.05: the grid waits for the averages, the frames are
    # not ICE's (0.1 % gives ICE's curve at most mu 0.02 here): stale at once
    t_step = t
    t = _steady(est, t, t + 0.04, 0.001, 0.05 * 9.81 * PROFILE.front_load_share)
    assert est.evidence_stale() or not est.excited(t)
    # once the grid takes those frames: every class fits them, the hold has ended
    t = _steady(est, t, t_step + 1.0, 0.001, 0.05 * 9.81 * PROFILE.front_load_share)
    assert t - est.last_excited_s < est.config.excitation_hold_s
    assert not est.excited(t)


def _accel_for_front_mu(mu: float, v_m_s: float = 20.0) -> float:
    """The acceleration at which each driven front wheel carries ``mu`` as the estimator reads
    it: half of ``m a`` + drag + rolling over the wheel's load with the load transfer."""
    p = PROFILE
    resist = 0.5 * p.air_density_kg_m3 * p.drag_area_m2 * v_m_s**2
    resist += p.rolling_resistance * p.mass_kg * GRAVITY_M_S2
    lo, hi = 0.0, 10.0
    for _ in range(60):  # bisection: the wheel's mu grows with a
        a = 0.5 * (lo + hi)
        if (p.mass_kg * a + resist) / 2.0 / p.normal_load_n_at(Wheel.FL, a) < mu:
            lo = a
        else:
            hi = a
    return lo


def test_dry_is_claimed_only_where_the_friction_used_reaches_the_dry_band() -> None:
    """On the estimator's own (LuGre) dry road a traction at mu 0.6 reads DRY, but a tyre whose
    curve peaks (a wet road at its peak of 0.7) gives the same frames: DRY is not proven there.
    Once mu 0.8 is used (the DRY band) no wetter road could have carried it: proven."""
    est = VehicleEstimator(PROFILE)
    t = _steady(est, 0.0, 3.0, 0.0, 0.0)
    slip = slip_for(PROFILE, 0.6, 20.0, 1.0)
    assert slip is not None
    t = _steady(est, t, t + 2.0, slip, _accel_for_front_mu(0.6))
    assert abs(est.wheels[Wheel.FL].mu - 0.6) < 0.03
    assert est.road_class is RoadClass.DRY and est.class_settled()
    assert est.dry_unproven()
    slip = slip_for(PROFILE, 0.82, 20.0, 1.0)
    assert slip is not None
    t = _steady(est, t, t + 1.0, slip, _accel_for_front_mu(0.82))
    assert est.wheels[Wheel.FL].mu >= 0.8
    _with_classes(est, {RoadClass.DRY: 1.0})
    assert not est.dry_unproven()
    t = _steady(est, t, t + est.config.excitation_hold_s + 0.1, 0.0, 0.0)  # coasting
    _with_classes(est, {RoadClass.DRY: 1.0})
    assert est.dry_unproven()  # the proof has aged (or the hold ended)
