"""Issue 16 item 8: estimates under calibration errors, one-wheel model and vehicle mode.

    .venv/bin/python scripts/calibration_sweep.py [--one-wheel] [--vehicle]

One wheel (roadest_can/experiments/calibration.py): the traction_steps (1.2 N m, theta
1 -> 1.6 -> 1.2) and paper (braking) scenarios, the virtual ECU's frames through the gateway core
of configs/gateway.yaml, with the torque signal off by -5..+5 % or the estimator's wheel inertia J
or normal load Fn off by -10 / +10 %, and the correct-data runs; writes
docs/results/calibration_sweep.{json,md}.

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

from roadest_can.gateway.config import OutputConfig
from roadest_can.gateway.vehicle_core import VehicleCore
from roadest_can.protocol.signal_map import VehicleSignalMap, load_any_signal_map
from roadest_can.protocol.status import Status
from roadest_can.protocol.vehicle_gate import VehicleGate
from roadest_can.resources import data_root
from roadest_can.vehicle.estimator import VehicleEstimator
from roadest_can.vehicle.profile import Wheel, load_vehicle_profile
from roadest_can.vehicle.road_class import RoadClass, classify_theta

ORDER = list(RoadClass)


def one_wheel() -> None:
    """The one-wheel sweep (roadest_can/experiments/calibration.py), written to docs/results."""
    from roadest_can.experiments.calibration import run_sweep, write_results

    result = run_sweep()
    for path in write_results(result, data_root() / "docs" / "results"):
        print(f"wrote {path}")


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
