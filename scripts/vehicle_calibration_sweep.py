"""Issue 16 item 8, vehicle mode: the car figures under calibration errors and other cars.

    .venv/bin/python scripts/vehicle_calibration_sweep.py [--out docs/results] [--jobs 2]
        [--scenarios car_dry_to_wet,car_ice_patch,car_snow_braking,car_cruise_dry]

Each case runs the four-wheel virtual ECU (``roadest_can.carsim``, the scenario's seed, no
foreign traffic) and the vehicle core over its frames in process
(``roadest_can.experiments.vehicle_eval``: the same VehicleCore and CarScorer as ``roadest-can
replay`` + ``roadest-can score``). Two kinds of case:

* **calibration errors** (the estimator believes ``compact_suv``, the car differs): the reported
  drive force (ENG2F41 FDRV, map ``toyota_rav4_2019_fdrv.yaml``) off by -5..+5 %; the wheel
  inertia the estimator assumes off by +-10 % (it enters only the drive-force path:
  ``F = F_drv - J w'/r^2``); the mass, and with it every normal load, off by +-10 % (both maps);
* **other cars** (robustness, not tuned on): the simulated car's tyre 30 % softer or 40 % stiffer
  than the profile's (sigma0), its mass 10 % higher, its sensors twice as noisy.

Per case and scenario: the time OK, the class right and within one class while OK, false
low-friction seconds on dry road, missed low-friction seconds while excited, and the time the
status says it cannot tell (DEGRADED, LOW_EXCITATION, CONVERGING) with the DEGRADED reasons.
Writes ``vehicle_calibration_sweep.json`` and ``.md`` in ``--out``.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
import sys
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path
from typing import Any

from roadest_can.carsim.scenario import CarScenario, load_car_scenario
from roadest_can.experiments.vehicle_eval import RAV4_MAP, car_frames, evaluate
from roadest_can.protocol.signal_map import VehicleSignalMap, load_any_signal_map
from roadest_can.resources import data_root
from roadest_can.vehicle.profile import VehicleProfile, load_vehicle_profile

FDRV_MAP = data_root() / "configs" / "signal_maps" / "toyota_rav4_2019_fdrv.yaml"
SCENARIOS = ("car_dry_to_wet", "car_ice_patch", "car_snow_braking", "car_cruise_dry")


@dataclasses.dataclass(frozen=True)
class Case:
    name: str
    kind: str  #: "calibration" or "other car"
    fdrv: bool = False  #: the map with the drive-force signal
    drive_force_error: float = 0.0  #: of the simulated FDRV
    est_mass: float = 1.0  #: estimator's mass / the car's
    est_inertia: float = 1.0  #: estimator's wheel inertia / the car's
    car_sigma0: float = 1.0  #: the simulated tyre's sigma0 / the profile's
    car_mass: float = 1.0  #: the simulated car's mass / the profile's
    noise: float = 1.0  #: the simulated sensor noise / the scenario's


CASES = (
    Case("nominal, m a_x", "calibration"),
    Case("mass -10 %", "calibration", est_mass=0.9),
    Case("mass +10 %", "calibration", est_mass=1.1),
    Case("nominal, FDRV", "calibration", fdrv=True),
    *(
        Case(f"FDRV {e:+.0%}", "calibration", fdrv=True, drive_force_error=e)
        for e in (-0.05, -0.02, 0.02, 0.05)
    ),  # fmt: skip
    Case("FDRV, J -10 %", "calibration", fdrv=True, est_inertia=0.9),
    Case("FDRV, J +10 %", "calibration", fdrv=True, est_inertia=1.1),
    Case("FDRV, mass -10 %", "calibration", fdrv=True, est_mass=0.9),
    Case("FDRV, mass +10 %", "calibration", fdrv=True, est_mass=1.1),
    Case("tyre sigma0 x0.7", "other car", car_sigma0=0.7),
    Case("tyre sigma0 x1.4", "other car", car_sigma0=1.4),
    Case("car mass +10 %", "other car", car_mass=1.1),
    Case("sensor noise x2", "other car", noise=2.0),
)


def _car(profile: VehicleProfile, case: Case) -> VehicleProfile:
    tyre = dataclasses.replace(profile.tyre, sigma0=profile.tyre.sigma0 * case.car_sigma0)
    return dataclasses.replace(profile, tyre=tyre, mass_kg=profile.mass_kg * case.car_mass)


def _scenario(scenario: CarScenario, case: Case) -> CarScenario:
    s = scenario.sensors
    sensors = dataclasses.replace(
        s,
        drive_force_error=case.drive_force_error,
        wheel_speed_noise_kmh=s.wheel_speed_noise_kmh * case.noise,
        accel_noise_m_s2=s.accel_noise_m_s2 * case.noise,
    )
    return dataclasses.replace(scenario, sensors=sensors)


def _belief(profile: VehicleProfile, case: Case) -> VehicleProfile:
    return dataclasses.replace(
        profile,
        mass_kg=profile.mass_kg * case.est_mass,
        wheel_inertia_kg_m2=profile.wheel_inertia_kg_m2 * case.est_inertia,
    )


def _sim_key(case: Case) -> tuple[float, float, float, float]:
    """What the simulated run depends on (cases with the same key share one run)."""
    return (case.drive_force_error, case.car_sigma0, case.car_mass, case.noise)


def run_group(cases: list[Case], scenario_name: str) -> list[dict[str, Any]]:
    """The cases of one simulated run of ``scenario_name`` (simulated once)."""
    profile = load_vehicle_profile("compact_suv")
    first = cases[0]
    frames = car_frames(_scenario(load_car_scenario(scenario_name), first), _car(profile, first))
    return [run_case(case, scenario_name, frames, profile) for case in cases]


def run_case(
    case: Case, scenario_name: str, frames: list[Any], profile: VehicleProfile
) -> dict[str, Any]:
    smap = load_any_signal_map(FDRV_MAP if case.fdrv else RAV4_MAP)
    assert isinstance(smap, VehicleSignalMap)
    result = evaluate(frames, _belief(profile, case), signal_map=smap)
    score = dataclasses.asdict(result.score)
    cannot = sum(result.status_s.get(k, 0.0) for k in ("DEGRADED", "LOW_EXCITATION", "CONVERGING"))
    return {
        "case": case.name,
        "scenario": scenario_name,
        "score": {
            k: (None if isinstance(v, float) and not math.isfinite(v) else v)
            for k, v in score.items()
        },  # fmt: skip
        "wrong_by_more_than_one_s": _wrong_by_more_than_one(result.trace),
        "cannot_tell_s": cannot,
        "status_s": result.status_s,
        "degraded_s": result.degraded_s,
    }


def _wrong_by_more_than_one(trace: list[Any]) -> float:
    from roadest_can.experiments.vehicle_eval import OUTPUT_PERIOD_S
    from roadest_can.protocol.status import Status

    return sum(OUTPUT_PERIOD_S for _, status, got, want in trace
               if status is Status.OK and abs(got - want) > 1)  # fmt: skip


def _pct(x: float | None) -> str:
    return "-" if x is None else f"{x * 100:.0f} %"


def markdown(rows: list[dict[str, Any]], scenarios: tuple[str, ...]) -> str:
    lines = [
        "# Vehicle mode under calibration errors and other cars (issue 16 item 8)",
        "",
        "Written by `.venv/bin/python scripts/vehicle_calibration_sweep.py` (the cases and the",
        "method are in its docstring); do not edit by hand. Per case, summed over the scenarios "
        + ", ".join(f"`{s}`" for s in scenarios)
        + ".",
        "",
        "| case | kind | OK s | right while OK | within one class while OK | wrong by > 1 class "
        "while OK, s | false low friction on dry, s | missed low friction, s of excited s | "
        "cannot tell (DEGRADED / LOW_EXC. / CONV.), s | main DEGRADED reasons (s) |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for case in CASES:
        mine = [r for r in rows if r["case"] == case.name]
        ok = sum(r["score"]["ok_s"] for r in mine)
        right = sum(r["score"]["ok_s"] * (r["score"]["class_accuracy_ok"] or 0.0) for r in mine)
        within = sum(r["score"]["ok_s"] * (r["score"]["within_one_class_ok"] or 0.0)
                     for r in mine)  # fmt: skip
        wrong2 = sum(r["wrong_by_more_than_one_s"] for r in mine)
        false = sum(r["score"]["false_low_friction_s"] for r in mine)
        missed = sum(r["score"]["missed_low_friction_s"] for r in mine)
        exc = sum(r["score"]["low_friction_excited_s"] for r in mine)
        deg = sum(r["status_s"].get("DEGRADED", 0.0) for r in mine)
        low = sum(r["status_s"].get("LOW_EXCITATION", 0.0) for r in mine)
        conv = sum(r["status_s"].get("CONVERGING", 0.0) for r in mine)
        reasons: dict[str, float] = {}
        for r in mine:
            for k, v in r["degraded_s"].items():
                reasons[k] = reasons.get(k, 0.0) + v
        top = "; ".join(
            f"{k} {v:.0f}" for k, v in sorted(reasons.items(), key=lambda kv: -kv[1])[:2]
        )
        lines.append(
            f"| {case.name} | {case.kind} | {ok:.1f} | {_pct(right / ok if ok else None)} | "
            f"{_pct(within / ok if ok else None)} | {wrong2:.2f} | {false:.2f} | "
            f"{missed:.1f} of {exc:.1f} | {deg:.0f} / {low:.0f} / {conv:.0f} | {top or '-'} |"
        )
    lines += ["", "Per scenario (OK s, right while OK, false low friction s, missed s):", ""]
    lines.append("| case | " + " | ".join(scenarios) + " |")
    lines.append("|---|" + "---|" * len(scenarios))
    for case in CASES:
        cells = []
        for name in scenarios:
            r = next(r for r in rows if r["case"] == case.name and r["scenario"] == name)
            s = r["score"]
            cells.append(
                f"{s['ok_s']:.1f} s, {_pct(s['class_accuracy_ok'])}, "
                f"{s['false_low_friction_s']:.2f}, {s['missed_low_friction_s']:.1f}"
            )
        lines.append(f"| {case.name} | " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=data_root() / "docs" / "results")
    parser.add_argument("--jobs", type=int, default=2)
    parser.add_argument("--scenarios", default=",".join(SCENARIOS))
    args = parser.parse_args(argv)
    scenarios = tuple(s for s in args.scenarios.split(",") if s)
    groups: dict[tuple[float, float, float, float], list[Case]] = {}
    for case in CASES:
        groups.setdefault(_sim_key(case), []).append(case)
    work = [(cases, name) for cases in groups.values() for name in scenarios]
    with ProcessPoolExecutor(max_workers=max(1, args.jobs)) as pool:
        rows = [row for rows in pool.map(run_group, *zip(*work, strict=True)) for row in rows]
    args.out.mkdir(parents=True, exist_ok=True)
    payload = {"command": "scripts/vehicle_calibration_sweep.py", "scenarios": scenarios,
               "cases": [dataclasses.asdict(c) for c in CASES], "runs": rows}  # fmt: skip
    (args.out / "vehicle_calibration_sweep.json").write_text(json.dumps(payload, indent=1) + "\n")
    text = markdown(rows, scenarios)
    (args.out / "vehicle_calibration_sweep.md").write_text(text)
    print(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
