"""Replay the shared 2019 RAV4 recording with compact_suv and the RAV4 map; measure and plot.

    .venv/bin/python scripts/vehicle_real_log.py [--log LOG] \
        [--plot docs/figures/rav4_2019_replay.png]

Prints: the replay summary; v_est against the mean of the four wheel speeds (RMS of the relative
difference over every estimate with a wheel-speed frame less than 20 ms old); the time share of
each status; whether any low-friction class (wet, snow, ice) was reported with status OK.
The numbers in docs/vehicle.md come from this script.
"""

from __future__ import annotations

import argparse
import csv
import math
import sys
import tempfile
from pathlib import Path

import numpy as np

from roadest_can.canlog import iter_log
from roadest_can.gateway.config import load_gateway_config
from roadest_can.gateway.daemon import apply_vehicle_flags
from roadest_can.protocol.signal_map import load_any_signal_map
from roadest_can.protocol.vehicle_gate import VehicleGate
from roadest_can.replay import replay
from roadest_can.resources import data_root

ROOT = data_root()
LOG = ROOT / "data" / "rav4_2019" / "2020-02-03-14-31-11_rav4_2019.candump.log"
MAP = ROOT / "configs" / "signal_maps" / "toyota_rav4_2019.yaml"


def wheel_means(log: Path) -> tuple[np.ndarray, np.ndarray]:
    """Times and the mean of the four wheel speeds (m/s) of every WHEEL_SPEEDS frame."""
    gate = VehicleGate(load_any_signal_map(MAP), lambda kind: 0.353)  # type: ignore[arg-type]
    times, means = [], []
    for frame in iter_log(log, None):
        sample = gate.process(frame)
        if sample is None:
            continue
        speeds = [v for k, v in sample.values.items() if k.startswith("wheel_")]
        if len(speeds) == 4:
            times.append(sample.t_s)
            means.append(sum(speeds) / 4.0)
    return np.array(times), np.array(means)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--log", type=Path, default=LOG)
    parser.add_argument("--plot", type=Path, default=None, help="write the figure (PNG)")
    args = parser.parse_args(argv)
    config = apply_vehicle_flags(load_gateway_config(), "compact_suv", str(MAP))
    with tempfile.TemporaryDirectory() as tmp:
        csv_path = Path(tmp) / "est.csv"
        report = replay(args.log, Path(tmp) / "out.log", config, csv_path=csv_path)
        with csv_path.open() as f:
            rows = list(csv.DictReader(f))
    print(report.summary())
    t = np.array([float(r["t_s"]) for r in rows])
    v_est = np.array([float(r["v_est_m_s"]) for r in rows])
    status = [r["status"] for r in rows]
    road = [r["road_class"] for r in rows]
    theta = np.array([float(r["theta"]) for r in rows])
    conf = np.array([float(r["confidence"]) for r in rows])
    text = ("status", "road_class", "degraded")
    finite = all(math.isfinite(float(x)) for r in rows for k, x in r.items() if k not in text)
    wt, wm = wheel_means(args.log)
    idx = np.searchsorted(wt, t, side="right") - 1
    fresh = (idx >= 0) & (t - wt[np.clip(idx, 0, None)] < 0.020) & (wm[np.clip(idx, 0, None)] > 1.0)
    print(f"estimates {len(rows)}, all finite: {finite}")
    if fresh.any():
        rel = (v_est[fresh] - wm[idx[fresh]]) / wm[idx[fresh]]
        rms = float(np.sqrt(np.mean(rel**2)))
        print(f"v_est vs mean wheel speed (> 1 m/s, frame < 20 ms old, {fresh.sum()} estimates): "
              f"RMS relative {rms * 100:.3f} %, max {np.max(np.abs(rel)) * 100:.3f} %")  # fmt: skip
    else:  # a parked car: no relative error to take; the absolute one instead
        print(f"v_est vs mean wheel speed: no estimate with the wheels above 1 m/s; "
              f"largest |v_est| {np.max(np.abs(v_est)):.3f} m/s, largest wheel mean "
              f"{np.max(np.abs(wm)) if len(wm) else 0.0:.3f} m/s")  # fmt: skip
    total = len(status)
    for name in ("OK", "CONVERGING", "LOW_EXCITATION", "DEGRADED", "SENSOR_TIMEOUT", "FAULT"):
        n = status.count(name)
        print(f"  {name:15s} {n / total * 100:5.1f} % of the time")
    low_ok = sum(1 for s, c in zip(status, road, strict=True) if s == "OK" and c != "DRY")
    print(f"low-friction class with status OK: {low_ok} estimates")
    reasons: dict[str, int] = {}
    for r in rows:
        for reason in filter(None, r["degraded"].split(";")):
            key = reason.replace(" (held)", "")
            reasons[key] = reasons.get(key, 0) + 1
    for reason, n in sorted(reasons.items(), key=lambda kv: -kv[1]):
        print(f"  DEGRADED because {reason}: {n / total * 100:.1f} % of the time")
    if args.plot is not None:
        plot(args.plot, t - t[0], v_est, wt - t[0], wm, status, theta, conf)
        print(f"figure: {args.plot}")
    return 0 if finite else 1


def plot(path: Path, t: np.ndarray, v_est: np.ndarray, wt: np.ndarray, wm: np.ndarray,
         status: list[str], theta: np.ndarray, conf: np.ndarray) -> None:  # fmt: skip
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    names = ["OK", "CONVERGING", "LOW_EXCITATION", "DEGRADED", "SENSOR_TIMEOUT", "FAULT"]
    code = np.array([names.index(s) for s in status])
    fig, ax = plt.subplots(3, 1, figsize=(10, 7.5), sharex=True)
    ax[0].plot(wt, wm, ".", ms=2, color="0.6", label="mean of the 4 wheel speeds")
    ax[0].plot(t, v_est, lw=1, label="v_est")
    ax[0].set_ylabel("m/s")
    ax[0].legend(loc="upper right")
    ax[0].set_title("2019 RAV4 recording, roadest-can replay --vehicle compact_suv "
                    "--signal-map toyota_rav4_2019.yaml")  # fmt: skip
    ax[1].plot(t, theta, lw=1, label="theta (held unless OK)")
    ax[1].plot(t, conf, lw=1, label="confidence of the most probable class")
    ax[1].legend(loc="upper right")
    ax[2].plot(t, code, drawstyle="steps-post", lw=1)
    ax[2].set_yticks(range(len(names)), names)
    ax[2].set_xlabel("s")
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=90)


if __name__ == "__main__":
    sys.exit(main())
