"""The vehicle estimator against a car simulator that is not ours (issue 16, "How it will be checked").

    .venv/bin/python scripts/foreign_car_check.py [--out docs/results/foreign_car_check.md]
        [--cycles cruise_dry,...] [--tyres slope,table] [--seed 1] [--jobs 2]

The simulator is ``tools/foreign_car`` (Magic Formula tyres, transient slip, pitch-lagged load
transfer, its own ABS/TCS and sensors; it shares no code with ``roadest_can.carsim`` or the
estimator). Per tyre set and drive cycle, in a temporary directory:

    (simulate) -> CYCLE.log        candump -L, the RAV4 DBC's layout, checksums, SimTruth*
    roadest-can replay CYCLE.log --out CYCLE_est.log --signal-map configs/signal_maps/toyota_rav4_2019.yaml \\
        --vehicle compact_suv --merge
    roadest-can score CYCLE_est.log --json CYCLE.json     (the project's car figures, beside ours)

and the figures scored from the simulator's own truth (``tools/foreign_car/check.py``): road
class right while OK (time-weighted), OK seconds two or more classes off, false low friction
with OK on dry road, DRY with OK on a low-friction road, seconds from the first excitation on
each low-friction stretch to the first OK low-friction claim (and to the right class), v_est.
Writes the markdown table to ``--out`` and the numbers to the same name with ``.json``.
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tools"))

from foreign_car.check import run_case  # noqa: E402
from foreign_car.cycles import CYCLES  # noqa: E402
from foreign_car.tyre import TYRE_SETS  # noqa: E402


def one(args: tuple[str, str, int]) -> dict[str, Any]:
    cycle, tyres, seed = args
    with tempfile.TemporaryDirectory() as tmp:
        result = run_case(CYCLES[cycle], TYRE_SETS[tyres], seed, Path(tmp))
    result["tyres"] = tyres
    return result


def _s(x: float | None) -> str:
    return "never" if x is None else f"{x:.2f} s"


def _pct(num: float, den: float) -> str:
    return "-" if den <= 0 else f"{100.0 * num / den:.1f} %"


def markdown(rows: list[dict[str, Any]], seed: int) -> str:
    lines = [
        "# The vehicle estimator on a foreign car simulator",
        "",
        f"Written by `.venv/bin/python scripts/foreign_car_check.py` (seed {seed}; the method "
        "is in its docstring, the simulator in `tools/foreign_car`); do not edit by hand. "
        "Times are estimate seconds (each RoadEstimate holds until the next). \"2+ off\": OK "
        "with a class two or more steps from the truth; \"false low\": OK with a low-friction "
        "class on dry road; \"DRY on low\": OK with DRY on a road that is not dry; \"detect\": "
        "from the first excitation (ABS, TCS or half the peak friction used) on a low-friction "
        "stretch to the first OK low-friction claim / the first OK right class.",
        "",
        "| tyres | cycle | true classes | OK s | right while OK | within one | 2+ off, s | "
        "false low, s | DRY on low, s | detect (low / right class) | DEGRADED / LOW_EXC. / "
        "CONV. s | v_est rel. RMS | `roadest-can score`: right while OK, false low s |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        truth = ", ".join(f"{k} {v:.0f} s" for k, v in r["true_class_s"].items())
        det = "; ".join(f"{_s(a)} / {_s(b)}" for a, b in zip(r["detect_s"], r["detect_right_s"],
                                                               strict=True)) or "-"  # fmt: skip
        st = r["status_s"]
        proj = r["roadest_score"]
        acc = proj.get("class_accuracy_ok")
        lines.append(
            f"| {r['tyres']} | {r['cycle']} | {truth} | {r['ok_s']:.1f} | "
            f"{_pct(r['right_ok_s'], r['ok_s'])} | {_pct(r['within_one_ok_s'], r['ok_s'])} | "
            f"{r['wrong_by_two_ok_s']:.2f} | {r['false_low_ok_s']:.2f} | "
            f"{r['dry_on_low_ok_s']:.2f} | {det} | {st.get('DEGRADED', 0):.0f} / "
            f"{st.get('LOW_EXCITATION', 0):.0f} / {st.get('CONVERGING', 0):.0f} | "
            f"{r['v_rel_rms'] * 100:.2f} % | "
            f"{'-' if acc is None else f'{acc * 100:.1f} %'}, {proj['false_low_friction_s']:.2f} |"
        )
    for tyres in sorted({r["tyres"] for r in rows}):
        mine = [r for r in rows if r["tyres"] == tyres]
        ok = sum(r["ok_s"] for r in mine)
        lines += [
            "",
            f"Tyres `{tyres}`, all cycles: OK {ok:.1f} s, right while OK "
            f"{_pct(sum(r['right_ok_s'] for r in mine), ok)}, within one "
            f"{_pct(sum(r['within_one_ok_s'] for r in mine), ok)}, two or more off "
            f"{sum(r['wrong_by_two_ok_s'] for r in mine):.2f} s, false low friction "
            f"{sum(r['false_low_ok_s'] for r in mine):.2f} s, DRY on low friction "
            f"{sum(r['dry_on_low_ok_s'] for r in mine):.2f} s.",
        ]
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=None)
    parser.add_argument("--cycles", default=",".join(CYCLES))
    parser.add_argument("--tyres", default=",".join(TYRE_SETS))
    parser.add_argument("--seed", type=int, default=1)
    parser.add_argument("--jobs", type=int, default=2)
    args = parser.parse_args(argv)
    cycles = [c for c in args.cycles.split(",") if c]
    tyres = [t for t in args.tyres.split(",") if t]
    for name in cycles:
        if name not in CYCLES:
            print(f"foreign_car_check: --cycles: unknown cycle {name!r}", file=sys.stderr)
            return 2
    for name in tyres:
        if name not in TYRE_SETS:
            print(f"foreign_car_check: --tyres: unknown tyre set {name!r}", file=sys.stderr)
            return 2
    work = [(c, t, args.seed) for t in tyres for c in cycles]
    with ProcessPoolExecutor(max_workers=max(1, args.jobs)) as pool:
        rows = list(pool.map(one, work))
    text = markdown(rows, args.seed)
    if args.out is not None:
        args.out.write_text(text)
        args.out.with_suffix(".json").write_text(json.dumps(rows, indent=1) + "\n")
    print(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
