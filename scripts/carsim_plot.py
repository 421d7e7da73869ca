"""Plot a four-wheel virtual ECU log: what the car's bus says beside the truth.

    roadest-can ecu --scenario car_ice_patch --log car_ice_patch.log
    python scripts/carsim_plot.py car_ice_patch.log docs/carsim_ice_patch.png

Panels: the four wheel speeds (WHEEL_SPEEDS, km/h) and the true speed; ACCEL_X and the brake
pressure; the true theta under each axle; the true slip of each wheel with the ABS and traction
control flags.
"""

from __future__ import annotations

import sys
from collections import defaultdict

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

from roadest_can.canlog import iter_log  # noqa: E402
from roadest_can.carsim import frames as fr  # noqa: E402
from roadest_can.protocol.codec import decode_frame  # noqa: E402

IDS = (fr.WHEEL_SPEEDS_ID, fr.KINEMATICS_ID, fr.BRAKE_MODULE_ID, fr.SIM_TRUTH_CAR_ID,
       fr.SIM_TRUTH_TYRE_ID)  # fmt: skip


def main() -> int:
    log_path, out = sys.argv[1], sys.argv[2]
    db = fr.car_db()
    series: dict[str, list[tuple[float, float]]] = defaultdict(list)
    t0 = None
    for frame in iter_log(log_path, IDS):
        t0 = frame.timestamp if t0 is None else t0
        t = frame.timestamp - t0
        if frame.arbitration_id in (fr.SIM_TRUTH_CAR_ID, fr.SIM_TRUTH_TYRE_ID):
            _, values = decode_frame(frame)  # type: ignore[arg-type]
        else:
            values = db.decode_message(frame.arbitration_id, bytes(frame.data))
        for name, value in values.items():
            if isinstance(value, (int, float)):
                series[name].append((t, float(value)))
    fig, axes = plt.subplots(4, 1, figsize=(10, 11), sharex=True)
    for wheel in ("FL", "FR", "RL", "RR"):
        _line(axes[0], series[f"WHEEL_SPEED_{wheel}"], f"WHEEL_SPEED_{wheel}", lw=0.8)
    _line(axes[0], [(t, v * 3.6) for t, v in series["v_fine"]], "true v", color="k", lw=1.2)
    axes[0].set_ylabel("km/h")
    _line(axes[1], series["ACCEL_X"], "ACCEL_X (m/s^2)", lw=0.6)
    ax_p = axes[1].twinx()
    _line(ax_p, series["BRAKE_PRESSURE"], "BRAKE_PRESSURE (bar)", color="tab:red", lw=0.8)
    ax_p.set_ylabel("bar")
    axes[1].set_ylabel("m/s^2")
    _line(axes[2], series["theta_front"], "theta front axle")
    _line(axes[2], series["theta_rear"], "theta rear axle", ls="--")
    axes[2].set_ylabel("theta")
    for wheel in ("fl", "fr", "rl", "rr"):
        _line(axes[3], series[f"slip_{wheel}"], f"slip {wheel}", lw=0.7)
    _line(axes[3], [(t, 0.3 * v) for t, v in series["abs_active"]], "ABS (0.3 = on)", color="k")
    _line(axes[3], [(t, 0.25 * v) for t, v in series["tcs_active"]], "TCS (0.25 = on)",
          color="grey")  # fmt: skip
    axes[3].set_ylabel("slip")
    axes[3].set_xlabel("s")
    for ax in axes:
        ax.grid(alpha=0.3)
        ax.legend(loc="upper right", fontsize=7, ncol=3)
    fig.suptitle(log_path.rsplit("/", 1)[-1])
    fig.tight_layout()
    fig.savefig(out, dpi=90)
    return 0


def _line(ax, points: list[tuple[float, float]], label: str, **style: object) -> None:  # type: ignore[no-untyped-def]
    if points:
        ts, vs = zip(*points, strict=True)
        ax.plot(ts, vs, label=label, **style)


if __name__ == "__main__":
    raise SystemExit(main())
