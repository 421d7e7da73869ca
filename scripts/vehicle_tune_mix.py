"""Tune the vehicle estimator's theta random walk (``theta_mix_per_s``) for ISE, eq. (20).

    .venv/bin/python scripts/vehicle_tune_mix.py

The PI-EKF's integral gain K_I was chosen by minimising the ISE of theta; the grid filter's
counterpart is the rate at which theta's posterior is mixed with its prior. Drives of
compact_suv (``roadest_can.experiments.car_drive``, the accelerate/cruise/brake cycle of
tests/vehicle) on roads whose theta steps dry -> ice -> wet -> dry every 14 s, seeds 10-12;
ISE of the posterior-mean theta against the truth, summed over the seeds.
"""

from __future__ import annotations

import dataclasses
import sys

from roadest_can.experiments.car_drive import drive
from roadest_can.vehicle.estimator import VehicleEkfConfig, VehicleEstimator, VehicleInputs
from roadest_can.vehicle.profile import load_vehicle_profile

sys.path.insert(0, "tests/vehicle")
from drive_helpers import cycle  # noqa: E402

ROAD = (1.0, 6.0, 1.6, 1.0)


def road(t_s: float) -> float:
    return ROAD[min(int(t_s // 14.0), len(ROAD) - 1)]


def ise(mix: float, seeds: tuple[int, ...] = (10, 11, 12)) -> float:
    profile = load_vehicle_profile("compact_suv")
    config = dataclasses.replace(VehicleEkfConfig(), theta_mix_per_s=mix)
    total = 0.0
    for seed in seeds:
        est = VehicleEstimator(profile, config)
        last_t = None
        for s in drive(profile, cycle, road, 56.0, seed=seed):
            inputs = VehicleInputs(accel_m_s2=s.accel_m_s2, brake_pressed=s.brake_pressed)
            est.step(s.t_s, s.wheels_m_s, inputs)
            if last_t is not None:
                total += (est.theta - s.theta) ** 2 * (s.t_s - last_t)
            last_t = s.t_s
    return total


def main() -> int:
    for mix in (0.02, 0.05, 0.1, 0.2, 0.5):
        print(f"theta_mix_per_s {mix:5.2f}: ISE {ise(mix):8.2f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
