"""The car plant's ROS2 step against scipy's Radau (rtol 1e-10, atol 1e-12), by step size.

    python scripts/carsim_accuracy.py

Three cases with constant inputs (no lock, no controller): a firm brake on a dry road (30 ms),
a hard brake on snow, theta 4 (the wheels lose 2/3 of their speed in 30 ms: the hardest case
short of a lock), and a drive torque on a dry road (0.5 s). Prints the largest error of v
(m/s), of the wheel speeds (rad/s) and of the bristle deflections (m) at the end.
"""

from __future__ import annotations

from scipy.integrate import solve_ivp

from roadest_can.carsim.plant import CarPlant, car_params
from roadest_can.vehicle.profile import load_vehicle_profile

CASES = (
    ("brake, dry", [0.0] * 4, [1200.0, 1200.0, 500.0, 500.0], 1.0, 0.03),
    ("hard brake, snow", [0.0] * 4, [1500.0, 1500.0, 700.0, 700.0], 4.0, 0.03),
    ("drive, dry", [600.0, 600.0, 0.0, 0.0], [0.0] * 4, 1.0, 0.5),
)


def main() -> int:
    params = car_params(load_vehicle_profile("compact_suv"), [0.01, -0.01, 0.005, 0.0])
    print("| case | step | v error (m/s) | omega error (rad/s) | z error (m) |")
    print("|---|---|---|---|---|")
    for name, drive, brake, theta, span in CASES:
        plant = CarPlant(params, 20.0)

        def rhs(_t: float, y: list[float], plant: CarPlant = plant, brake=brake, drive=drive,
                theta=theta) -> list[float]:  # fmt: skip
            signed = [b if w > 0 else -b for b, w in zip(brake, y[1:5], strict=True)]
            return plant._rhs(list(y), drive, signed, [theta] * 4, jac=False)[0]

        ref = solve_ivp(rhs, (0.0, span), plant.state, method="Radau", rtol=1e-10, atol=1e-12)
        y_ref = ref.y[:, -1]
        for h in (2e-3, 1e-3, 5e-4, 2.5e-4):
            sim = CarPlant(params, 20.0)
            for _ in range(round(span / h)):
                sim.step(h, drive, brake, [theta] * 4)
            y = sim.state
            ev = abs(y[0] - y_ref[0])
            ew = max(abs(y[i] - y_ref[i]) for i in range(1, 5))
            ez = max(abs(y[i] - y_ref[i]) for i in range(5, 9))
            print(f"| {name} | {h * 1e3:g} ms | {ev:.1e} | {ew:.1e} | {ez:.1e} |")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
