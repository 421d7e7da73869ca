"""Cost of one predict+update (1 ms, paper operating point) per estimator kind, and filterpy's EKF.

    .venv/bin/python benchmarks/estimator_step.py

filterpy's ``ExtendedKalmanFilter`` runs the same model (3 states, one Taylor-2 step, ``H = [0, 1,
0]``) with numpy matrices; the target is ``pi_ekf <= 1/5`` of its time. Timed with ``timeit``
(best of 5 repeats of 2000 steps).
"""

from __future__ import annotations

import timeit

import numpy as np

from roadest_can.estimators.config import EstimatorConfig, make_estimator
from roadest_can.physics.lugre import linearise
from roadest_can.physics.params import load_vehicle_params

N = 2000


def _estimator_step_us(kind: str) -> float:
    params = load_vehicle_params()
    est = make_estimator(EstimatorConfig.from_mapping({"kind": kind, "K_I": 0.007}), params)
    est.reset(0.0, 118.0, v_m_s=30.0)
    state = {"t": 0.0}

    def step() -> None:
        t = state["t"] + 1e-3
        state["t"] = t
        est.predict(t, -1.8)
        est.update(t, 118.0 - 0.4 * t)

    return 1e6 * min(timeit.repeat(step, number=N, repeat=5)) / N


def _filterpy_step_us() -> float:
    from filterpy.kalman import ExtendedKalmanFilter

    params = load_vehicle_params()
    ekf = ExtendedKalmanFilter(dim_x=3, dim_z=1)
    ekf.x = np.array([[30.0], [118.0], [0.0]])
    ekf.P = np.diag([1.0, 0.1, 1e-4])
    ekf.R = np.array([[0.1]])
    h = 1e-3
    q = np.diag([1e-6, 1e-4, 1e-10]) * h
    H = np.array([[0.0, 1.0, 0.0]])
    state = {"t": 0.0}

    def step() -> None:
        state["t"] += h
        v, w, z = ekf.x[:, 0]
        lin = linearise(v, w, z, -1.8, 1.2, params)
        A, f = np.array(lin.dfdx), np.array(lin.f)
        ekf.F = np.eye(3) + h * A + 0.5 * h * h * A @ A
        ekf.Q = q
        ekf.x = ekf.x + (h * f + 0.5 * h * h * A @ f).reshape(3, 1)
        ekf.P = ekf.F @ ekf.P @ ekf.F.T + ekf.Q
        ekf.update(np.array([[118.0 - 0.4 * state["t"]]]), lambda x: H, lambda x: H @ x)

    return 1e6 * min(timeit.repeat(step, number=N, repeat=5)) / N


def main() -> int:
    ref = _filterpy_step_us()
    print(f"filterpy ExtendedKalmanFilter: {ref:.1f} us per predict+update")
    for kind in ("pi_ekf", "change_ekf", "augmented_ekf", "passivity"):
        us = _estimator_step_us(kind)
        print(f"{kind}: {us:.1f} us per predict+update ({us / ref:.2f} of filterpy)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
