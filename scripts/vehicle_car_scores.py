"""The car figures of the vehicle estimator on the car scenarios, through the commands a user runs.

    .venv/bin/python scripts/vehicle_car_scores.py [--out docs/results/vehicle_car_scores.md]
        [--scenarios car_dry_to_wet,...] [--signal-map configs/signal_maps/toyota_rav4_2019.yaml]

Per scenario, in a temporary directory:

    roadest-can ecu --scenario NAME --log NAME.log
    roadest-can replay NAME.log --out est.log --signal-map MAP --vehicle compact_suv --merge
    roadest-can score est.log --json score.json

and a table of the ``car`` entry of each score.json (class right while OK, false low friction
on dry road, missed low friction while excited, delay to the new class, v_est relative RMS).
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
from pathlib import Path

from roadest_can.resources import data_root

SCENARIOS = ("car_dry_to_wet", "car_ice_patch", "car_cruise_dry", "car_snow_braking",
             "car_sensor_faults")  # fmt: skip
MAP = data_root() / "configs" / "signal_maps" / "toyota_rav4_2019.yaml"


def score(name: str, smap: Path, tmp: Path) -> dict[str, object]:
    cli = [sys.executable, "-m", "roadest_can"]
    log, est, out = tmp / f"{name}.log", tmp / f"{name}_est.log", tmp / f"{name}.json"
    subprocess.run([*cli, "ecu", "--scenario", name, "--log", str(log)], check=True,
                   stderr=subprocess.DEVNULL)  # fmt: skip
    subprocess.run([*cli, "replay", str(log), "--out", str(est), "--signal-map", str(smap),
                    "--vehicle", "compact_suv", "--merge"], check=True,
                   stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)  # fmt: skip
    subprocess.run([*cli, "score", str(est), "--json", str(out)], check=True,
                   stdout=subprocess.DEVNULL)  # fmt: skip
    report = json.loads(out.read_text())
    return {"car": report["car"], "estimate_status": report["estimate_status"]}


def _delays(car: dict[str, object]) -> str:
    delays = car.get("change_delays_s") or []
    assert isinstance(delays, list)
    if not delays:
        return "no change"
    return ", ".join("never" if d is None else f"{d:.2f} s" for d in delays)


def table(results: dict[str, dict[str, object]], smap: Path) -> str:
    lines = [
        "# The vehicle estimator on the car scenarios (replay + score)",
        "",
        f"Written by `.venv/bin/python scripts/vehicle_car_scores.py` with the map "
        f"`{smap.relative_to(data_root()) if smap.is_relative_to(data_root()) else smap}` "
        "and `--vehicle compact_suv` (the commands are in its docstring).",
        "",
        "| scenario | OK time | class right while OK | within one class | false low friction on "
        "dry | missed low friction (of excited) | delay to the new class | v_est relative RMS |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for name, r in results.items():
        car = r["car"]
        assert isinstance(car, dict)
        acc, within = car.get("class_accuracy_ok"), car.get("within_one_class_ok")
        lines.append(
            f"| {name} | {car['ok_s']:.1f} s | "
            f"{'-' if acc is None else f'{acc * 100:.1f} %'} | "
            f"{'-' if within is None else f'{within * 100:.1f} %'} | "
            f"{car['false_low_friction_s']:.2f} s | {car['missed_low_friction_s']:.2f} of "
            f"{car['low_friction_excited_s']:.2f} s | {_delays(car)} | "
            f"{car['v_est_rel_rms'] * 100:.2f} % |"
        )
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=None)
    parser.add_argument("--scenarios", default=",".join(SCENARIOS))
    parser.add_argument("--signal-map", type=Path, default=MAP)
    args = parser.parse_args(argv)
    smap = args.signal_map.resolve()
    with tempfile.TemporaryDirectory() as tmp:
        results = {n: score(n, smap, Path(tmp)) for n in args.scenarios.split(",") if n}
    text = table(results, smap)
    if args.out is not None:
        args.out.write_text(text)
        args.out.with_suffix(".json").write_text(json.dumps(results, indent=1) + "\n")
    print(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
