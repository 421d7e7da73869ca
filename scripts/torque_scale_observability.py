"""Is a torque calibration error observable in the one-wheel model? An experiment, not product.

    .venv/bin/python scripts/torque_scale_observability.py --torque-scale 1.04 [--p-beta0 0.0025]

A 5-state EKF ``(v, omega, z, theta, beta)`` with the torque input scaled by ``beta``
(``J omega' = beta u - r F``, ``beta' = 0`` plus a small random walk), numerical Jacobians,
4 Euler substeps per 1 ms sample, Joseph update, theta a random walk of change_ekf's density and
clamped to [0.3, 4]; no CUSUM. It runs ``simulate(traction_steps)`` (true plant) with the torque
the estimator sees multiplied by ``--torque-scale``, and prints theta's ISE and, every second,
theta and beta (the true beta is ``1 / torque_scale``). ``--p-beta0 0`` is the same filter with
beta known (= 1). Slow (numpy, ~1 min): it measures observability, not a product path.
"""

from __future__ import annotations

import argparse
import math
import sys

import numpy as np

from roadest_can.physics import lugre
from roadest_can.physics.params import load_vehicle_params
from roadest_can.physics.scenario import load_scenario
from roadest_can.physics.simulator import simulate

PARAMS = load_vehicle_params()
Q_DENSITY = np.diag([1e-6, 1e-4, 1e-10, 5e-3, 1e-6])  #: (v, omega, z, theta, beta) per s
NOISE_VARIANCE = 0.1  #: R of the estimator, (rad/s)^2 (the gateway's configured value)
SUBSTEPS = 4


def rates(x: np.ndarray, torque_nm: float) -> np.ndarray:
    v, omega, z, theta, beta = x
    dv, domega, dz = lugre.derivatives(v, omega, z, beta * torque_nm, theta, PARAMS)
    return np.array([dv, domega, dz, 0.0, 0.0])


def jacobian(x: np.ndarray, torque_nm: float) -> np.ndarray:
    a = np.zeros((5, 5))
    f0 = rates(x, torque_nm)
    for i in range(5):
        h = 1e-9 if i == 2 else 1e-6 * max(1.0, abs(x[i]))
        xp = x.copy()
        xp[i] += h
        a[:, i] = (rates(xp, torque_nm) - f0) / h
    return a


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--torque-scale", type=float, default=1.04)
    parser.add_argument("--p-beta0", type=float, default=0.05**2, help="prior variance of beta")
    parser.add_argument("--scenario", default="traction_steps")
    args = parser.parse_args()
    sim = simulate(load_scenario(args.scenario), PARAMS)
    t_s, y = sim.t_s, sim.y
    u = sim.u * args.torque_scale
    x = np.array([y[0] * PARAMS.r, y[0], 0.0, 1.0, 1.0])
    p = np.diag([1.0, 0.1, 1e-4, 0.003, args.p_beta0])
    h_row = np.array([0.0, 1.0, 0.0, 0.0, 0.0])
    ise = 0.0
    print(f"torque scale {args.torque_scale}: true beta {1 / args.torque_scale:.4f}")
    for k in range(1, len(t_s)):
        dt = t_s[k] - t_s[k - 1]
        h = dt / SUBSTEPS
        for _ in range(SUBSTEPS):
            f_d = np.eye(5) + jacobian(x, u[k - 1]) * h
            x = x + h * rates(x, u[k - 1])
            p = f_d @ p @ f_d.T + Q_DENSITY * h
        s = p[1, 1] + NOISE_VARIANCE
        gain = p[:, 1] / s
        x = x + gain * (y[k] - x[1])
        ikh = np.eye(5) - np.outer(gain, h_row)
        p = ikh @ p @ ikh.T + np.outer(gain, gain) * NOISE_VARIANCE  # Joseph form
        x[3] = min(max(x[3], 0.3), 4.0)
        ise += (x[3] - sim.theta[k]) ** 2 * dt
        if k % 1000 == 0:
            print(f"t {t_s[k]:5.1f} s  theta {sim.theta[k]:.2f} est {x[3]:.3f}  "
                  f"beta {x[4]:.4f} +- {math.sqrt(p[4, 4]):.4f}")  # fmt: skip
    print(f"theta ISE {ise:.3f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
