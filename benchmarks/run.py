"""Runs the benchmarks of the product against its peers and writes ``results.json``.

    .venv/bin/python benchmarks/run.py --out benchmarks/results.json \
        --report docs/results/benchmarks.md                               (make bench, ~15 min)
    .venv/bin/python benchmarks/run.py --quick --out /tmp/quick.json      (under a minute)

Sections (``--section``, default all): ``estimator`` (figure 1), ``codec`` (2), ``replay`` (3),
``live`` (4, in a child process of its own so its CPU, memory and GIL figures are its alone),
``fleet`` (5, the fleet on Dask; needs the [fleet] extra), ``vehicle`` (6, the vehicle mode: its
estimator's step beside the PI-EKF's, replay of a car log, live CPU at a car's 100 Hz inputs; in a
child process too); ``compile`` (which modules must be compiled, ``benchmarks/compile_sets.py``;
only when asked for). A run of some sections into an existing ``--out`` file replaces only their
entries (each with the machine facts of its own run).
Every figure is measured side by side with its baseline in the same run and reported with the
ratio; fast paths are checked against the reference paths in the same run. ``--report`` renders
the results (all of them, after a partial run's update) as docs/results/benchmarks.md
(benchmarks/report.py); docs/performance.md explains the figures.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from benchmarks import (  # noqa: E402
    codec,
    compile_sets,
    estimator_step,
    fleet_bench,
    live_bench,
    replay_bench,
    report,
    vehicle_bench,
)
from benchmarks.common import ROOT, machine_info  # noqa: E402

SECTIONS = {
    "estimator": estimator_step.run,
    "codec": codec.run,
    "replay": replay_bench.run,
    "live": live_bench.run,
    "fleet": fleet_bench.run,
    "vehicle": vehicle_bench.run,
    "compile": compile_sets.run,
}
#: sections run in a child process of their own (their CPU, memory and GIL figures are theirs)
CHILD_SECTIONS = ("live", "vehicle")
#: what a run without --section measures (``compile`` rebuilds the package several times: asked
#: for by name)
DEFAULT_SECTIONS = ["estimator", "codec", "replay", "live", "fleet", "vehicle"]


def run_in_child(section: str, quick: bool) -> dict[str, Any]:
    cmd = [sys.executable, str(Path(__file__).resolve()), "--section", section, "--child"]
    if quick:
        cmd.append("--quick")
    # as the systemd unit and the image run the daemon: one BLAS thread (its worker threads
    # would spin beside the loop; docs/performance.md)
    env = dict(os.environ, OPENBLAS_NUM_THREADS="1", OMP_NUM_THREADS="1")
    done = subprocess.run(cmd, cwd=ROOT, env=env, capture_output=True, text=True, check=False)
    if done.returncode != 0:
        raise RuntimeError(f"{section} benchmark failed:\n{done.stderr}")
    result: dict[str, Any] = json.loads(done.stdout)
    return result


def run(sections: list[str], quick: bool) -> dict[str, Any]:
    results: dict[str, Any] = {"machine": machine_info(), "quick": quick, "sections": {}}
    for name in sections:
        started = time.perf_counter()
        print(f"[bench] {name} ...", file=sys.stderr, flush=True)
        if name in CHILD_SECTIONS:
            figures = run_in_child(name, quick)
        else:
            figures = SECTIONS[name](quick)
        figures["section_wall_s"] = time.perf_counter() - started
        results["sections"][name] = figures
        print(f"[bench] {name} done in {figures['section_wall_s']:.1f} s", file=sys.stderr)
    results["machine"]["load_average_end"] = list(__import__("os").getloadavg())
    return results


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, help="results JSON (default: print)")
    parser.add_argument("--quick", action="store_true", help="small sizes (a test runs this)")
    parser.add_argument("--section", action="append", choices=sorted(SECTIONS),
                        help="run only these sections (repeatable)")  # fmt: skip
    parser.add_argument("--report", type=Path, help="also render the results as this Markdown")
    parser.add_argument("--child", action="store_true", help=argparse.SUPPRESS)
    args = parser.parse_args(argv)
    sections = args.section or DEFAULT_SECTIONS
    if args.child:  # one section, figures as JSON on stdout
        print(json.dumps(SECTIONS[sections[0]](args.quick)))
        return 0
    results = run(sections, args.quick)
    if args.section and args.out and args.out.exists():  # some sections: update their entries
        previous = json.loads(args.out.read_text())
        for figures in results["sections"].values():
            figures["machine"] = results["machine"]
        previous["sections"].update(results["sections"])
        results = previous
    text = json.dumps(results, indent=2, sort_keys=False)
    if args.out:
        args.out.parent.mkdir(parents=True, exist_ok=True)
        args.out.write_text(text + "\n")
    else:
        print(text)
    if args.report:
        report.write(results, args.report, str(args.out) if args.out else "the printed results")
    return 0


if __name__ == "__main__":
    sys.exit(main())
