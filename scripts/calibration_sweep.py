"""Issue 16 item 8: estimates under calibration errors, one-wheel model and vehicle mode.

    .venv/bin/python scripts/calibration_sweep.py [--one-wheel] [--vehicle]

One wheel: the paper_traction scenario (1 kHz, R 0.1, theta 1 -> 1.25 -> 1.67) on the true
plant, read by the gateway's default estimator (change_ekf) whose torque input is off by
-5..+5 % or whose wheel inertia J or normal load Fn is off by -10 / +10 %. Printed: theta ISE
(holding theta = 1 scores the 'hold' line), the share of the run the gateway would call OK
(observable and theta_std <= 0.08), and the share of that OK time with the road class wrong
by more than one step (classes of roadest_can.vehicle.road_class with the paper's mu_s).

Vehicle: the compact_suv drive of tests/vehicle (accelerations, cruise, brakings; 28 s,
roadest_can.experiments.car_drive) on dry, wet, snow and ice, read by the vehicle estimator
whose mass (the force from m a) is off by -10..+10 % or whose driven wheels read 0.3 % fast
(a radius error). Printed per case: the share of time OK, and of that time the share with the
class wrong by more than one step and with any wrong class.
"""

from __future__ import annotations

import argparse
import dataclasses
import sys

import numpy as np

from roadest_can.estimators.config import EstimatorConfig, make_estimator
from roadest_can.gateway.config import OutputConfig
from roadest_can.gateway.vehicle_core import VehicleCore
from roadest_can.physics.params import load_vehicle_params
from roadest_can.physics.scenario import load_scenario
from roadest_can.physics.simulator import simulate
from roadest_can.protocol.signal_map import VehicleSignalMap, load_any_signal_map
from roadest_can.protocol.status import Status
from roadest_can.protocol.vehicle_gate import VehicleGate
from roadest_can.resources import data_root
from roadest_can.vehicle.estimator import VehicleEstimator
from roadest_can.vehicle.profile import Wheel, load_vehicle_profile
from roadest_can.vehicle.road_class import RoadClass, classify_theta

ORDER = list(RoadClass)


def one_wheel() -> None:
    truth_params = load_vehicle_params()
    sim = simulate(load_scenario("paper_traction"))
    cfg = EstimatorConfig.from_mapping({"kind": "change_ekf", "noise_variance": 0.1})
    cases = [("true inputs", 1.0, {})]
    cases += [(f"torque {e:+.0%}", 1.0 + e, {}) for e in (-0.05, -0.02, 0.02, 0.05)]
    cases += [(f"J {e:+.0%}", 1.0, {"J": truth_params.J * (1 + e)}) for e in (-0.1, 0.1)]
    cases += [(f"Fn {e:+.0%}", 1.0, {"Fn": truth_params.Fn * (1 + e)}) for e in (-0.1, 0.1)]
    dt = 1.0 / sim.scenario.rate_hz
    hold = float(np.sum((sim.theta - 1.0) ** 2) * dt)
    print(f"one wheel, paper_traction: holding theta = 1 scores ISE {hold:.3f}")
    print("case           ISE     OK share  wrong>1 class while OK  any wrong while OK")
    for name, torque_scale, change in cases:
        params = dataclasses.replace(truth_params, **change)
        est = make_estimator(cfg, params)
        times, torques, omegas = sim.t_s.tolist(), sim.u.tolist(), sim.y.tolist()
        est.reset(times[0], omegas[0])
        err2 = ok = wrong = wrong_any = 0.0
        for k in range(1, len(times)):
            est.predict(times[k], torques[k - 1] * torque_scale)
            est.update(times[k], omegas[k])
            theta, truth = est.theta, float(sim.theta[k])
            err2 += (theta - truth) ** 2 * dt
            if est.observable and est.theta_std <= OutputConfig().converged_theta_std:
                ok += dt
                got = classify_theta(max(theta, 1e-6), truth_params.mu_s)
                want = classify_theta(truth, truth_params.mu_s)
                wrong += dt if abs(ORDER.index(got) - ORDER.index(want)) > 1 else 0.0
                wrong_any += dt if got is not want else 0.0
        duration = times[-1] - times[0]
        share = wrong / ok if ok else 0.0
        share_any = wrong_any / ok if ok else 0.0
        print(f"{name:14s} {err2:7.3f}  {ok / duration:6.1%}   {share:6.1%}"
              f"                  {share_any:6.1%}")  # fmt: skip


def vehicle() -> None:
    sys.path.insert(0, str(data_root() / "tests" / "vehicle"))
    from drive_helpers import cycle  # the drive of the tests
    from rav4_bus import MAP, Rav4Bus

    from roadest_can.experiments.car_drive import drive

    truth = load_vehicle_profile("compact_suv")
    smap = load_any_signal_map(MAP)
    assert isinstance(smap, VehicleSignalMap)
    cases = [("true", 1.0, 0.0)]
    cases += [(f"mass {e:+.0%}", 1.0 + e, 0.0) for e in (-0.1, -0.05, 0.05, 0.1)]
    cases += [("radius 0.3%", 1.0, 0.003)]
    print("vehicle, compact_suv drive of 28 s")
    print("case          theta  class  OK share  wrong>1 while OK  any wrong while OK")
    for name, mass_scale, offset in cases:
        for theta in (1.0, 1.6, 3.0, 6.0):
            profile = dataclasses.replace(truth, mass_kg=truth.mass_kg * mass_scale)
            radius = {f"wheel_{w.value}": profile.wheel_radius(w) for w in Wheel}
            core = VehicleCore(VehicleGate(smap, radius.__getitem__),
                               VehicleEstimator(profile), profile, OutputConfig())  # fmt: skip
            bus = Rav4Bus()
            want = classify_theta(theta, truth.tyre.mu_s)
            ok = wrong1 = wrong = n = 0
            next_tick = 0.0
            for s in drive(truth, cycle, lambda t, th=theta: th, 28.0, seed=7, slip_offset=offset):
                for frame in bus.frames(s):
                    core.on_frame(frame)
                while next_tick <= s.t_s:
                    core.tick(next_tick)
                    next_tick += 0.01
                    n += 1
                    assert core.last is not None and core.last_condition is not None
                    if core.last.status is Status.OK:
                        ok += 1
                        got = core.last_condition.road_class
                        d = abs(ORDER.index(got) - ORDER.index(want))
                        wrong1 += d > 1
                        wrong += d > 0
            share1 = wrong1 / ok if ok else 0.0
            share = wrong / ok if ok else 0.0
            print(f"{name:13s} {theta:5.1f}  {want.name:5s}  {ok / n:6.1%}   "
                  f"{share1:6.1%}            {share:6.1%}")  # fmt: skip


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--one-wheel", action="store_true")
    parser.add_argument("--vehicle", action="store_true")
    args = parser.parse_args()
    if args.one_wheel or not args.vehicle:
        one_wheel()
    if args.vehicle or not args.one_wheel:
        vehicle()
    return 0


if __name__ == "__main__":
    sys.exit(main())
