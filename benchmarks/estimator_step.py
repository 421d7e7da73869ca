"""Figure 1: one estimator step (predict + update, Jacobians included) against its peers.

Every estimator runs the paper scenario's decoded inputs (1 kHz: at each sample ``predict(t, u)``
then ``update(t, omega)``). The PI-EKF's own equations also run through filterpy's
``ExtendedKalmanFilter`` and through plain numpy (:mod:`benchmarks.baselines`); their estimates
are compared with the product's step by step.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any

from benchmarks.baselines import FilterpyPiEkf, NumpyPiEkf
from benchmarks.common import paper_inputs, ratio, side_by_side, vehicle
from roadest_can.estimators.config import EstimatorConfig, make_estimator
from roadest_can.estimators.pi_ekf import PiEkf

KINDS = ("pi_ekf", "passivity", "augmented_ekf", "change_ekf")
NOISE_VARIANCE = 0.1  #: (rad/s)^2, the gateway's default R


def build(kind: str) -> Any:
    config = EstimatorConfig.from_mapping({"kind": kind, "noise_variance": NOISE_VARIANCE})
    return make_estimator(config, vehicle())


def _runner(est: Any, samples: Sequence[tuple[float, float, float]]) -> Callable[[], None]:
    t0, _, y0 = samples[0]
    rest = samples[1:]

    def run() -> None:
        est.reset(t0, y0)
        predict, update = est.predict, est.update
        for t, u, y in rest:
            predict(t, u)
            update(t, y)

    return run


def trajectories(
    samples: Sequence[tuple[float, float, float]],
) -> dict[str, list[tuple[float, float, float, float]]]:
    """``(theta, v, omega, z)`` after every step, for the product and both peers.

    The product runs through its reset hold first (where it carries the joint state-theta
    covariance, see ``NumpyPiEkf.seed_from``); the peers then start from its state and all three
    run the same samples from there.
    """
    pi = build("pi_ekf")
    assert isinstance(pi, PiEkf)
    t0, _, y0 = samples[0]
    pi.reset(t0, y0)
    start = 1
    while pi.in_reset_hold or samples[start - 1][0] - t0 < pi.reset_hold_s:
        t, u, y = samples[start]
        pi.predict(t, u)
        pi.update(t, y)
        start += 1
    peers = (("numpy", NumpyPiEkf(pi)), ("filterpy", FilterpyPiEkf(pi)))
    for _, peer in peers:
        peer.seed_from(pi)
    out: dict[str, list[tuple[float, float, float, float]]] = {}
    for name, est in (("pi_ekf", pi), *peers):
        rows = []
        for t, u, y in samples[start:]:
            est.predict(t, u)
            est.update(t, y)
            x = est.x if isinstance(est, PiEkf) else est.state
            rows.append((float(est.theta), float(x[0]), float(x[1]), float(x[2])))
        out[name] = rows
    return out


def agreement(samples: Sequence[tuple[float, float, float]]) -> dict[str, float]:
    """Largest absolute differences of theta and of the state between the product and the peers."""
    runs = trajectories(samples)
    ours = runs["pi_ekf"]
    result: dict[str, float] = {"steps": float(len(ours))}
    for peer in ("filterpy", "numpy"):
        theirs = runs[peer]
        result[f"theta_max_abs_diff_vs_{peer}"] = max(
            abs(a[0] - b[0]) for a, b in zip(ours, theirs, strict=True)
        )
        result[f"state_max_abs_diff_vs_{peer}"] = max(
            abs(a[i] - b[i]) for a, b in zip(ours, theirs, strict=True) for i in (1, 2, 3)
        )
    result["final_theta"] = ours[-1][0]
    return result


def vehicle_runner(quick: bool) -> tuple[Callable[[], None], int]:
    """A run of the vehicle estimator's step (one 80 Hz wheel-speed frame with acceleration and
    brake) over a simulated drive of compact_suv (``roadest_can.experiments.car_drive``:
    accelerations, cruise, brakings on a dry road), and its number of steps."""
    from roadest_can.experiments.car_drive import drive
    from roadest_can.vehicle.estimator import VehicleEstimator, VehicleInputs
    from roadest_can.vehicle.profile import load_vehicle_profile

    profile = load_vehicle_profile("compact_suv")

    def demand(t: float) -> float:
        phase = t % 14.0
        return (
            0.0
            if phase < 2
            else 1.5
            if phase < 6
            else 0.0
            if phase < 9
            else -2.5
            if phase < 12
            else 0.0
        )

    duration = 7.0 if quick else 28.0
    frames = [
        (s.t_s, s.wheels_m_s, VehicleInputs(accel_m_s2=s.accel_m_s2, brake_pressed=s.brake_pressed))
        for s in drive(profile, demand, lambda t: 1.0, duration, seed=0)
    ]

    def run_vehicle() -> None:
        est = VehicleEstimator(profile)
        for t, wheels, inputs in frames:
            est.step(t, wheels, inputs)

    return run_vehicle, len(frames)


def vehicle_step(quick: bool) -> dict[str, Any]:
    """The vehicle estimator's step on :func:`vehicle_runner`'s drive."""
    run_vehicle, steps = vehicle_runner(quick)
    best = side_by_side({"vehicle_ekf": run_vehicle}, 2 if quick else 3)
    return {"steps": steps, "step_us": 1e6 * best["vehicle_ekf"] / steps, "rate_hz": 80.0}


def run(quick: bool) -> dict[str, Any]:
    samples = paper_inputs()
    if quick:
        samples = samples[:1500]
    repeat = 2 if quick else 5
    pi = build("pi_ekf")
    assert isinstance(pi, PiEkf)
    fns = {kind: _runner(pi if kind == "pi_ekf" else build(kind), samples) for kind in KINDS}
    fns["filterpy_ekf"] = _runner(FilterpyPiEkf(pi), samples)
    fns["numpy_ekf"] = _runner(NumpyPiEkf(pi), samples)
    best = side_by_side(fns, repeat)
    steps = len(samples) - 1
    step_us = {name: 1e6 * t / steps for name, t in best.items()}
    figures = {
        name: {
            "step_us": us,
            "filterpy_step_us": step_us["filterpy_ekf"],
            "ratio_to_filterpy": ratio(us, step_us["filterpy_ekf"]),
            "ratio_to_numpy": ratio(us, step_us["numpy_ekf"]),
        }
        for name, us in step_us.items()
    }
    pi_ratio = figures["pi_ekf"]["ratio_to_filterpy"]
    return {
        "steps": steps,
        "repeat": repeat,
        "estimators": figures,
        "vehicle_ekf": vehicle_step(quick),
        "agreement": agreement(samples),
        "target": "PI-EKF step <= 1/5 of filterpy's, identical estimates",
        "target_met": pi_ratio <= 0.2,
    }
