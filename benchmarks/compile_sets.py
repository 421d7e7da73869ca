"""What must be compiled: replay CPU time with smaller sets of compiled modules.

    .venv/bin/python benchmarks/run.py --section compile --out benchmarks/results.json \
        --report docs/results/benchmarks.md       (8 builds: 11-13 min at load 9-10)
    .venv/bin/python benchmarks/compile_sets.py [--seconds 600]        (the same, printed)

For each set below the sources are copied to a temporary directory, built there with only that
set compiled (``setup.py build_ext --inplace`` with ``COMPILED_MODULES`` replaced), and two
replays run three times each in a child process, interleaved with the other sets': one
generated one-wheel log (the paper scenario tiled, ``benchmarks/loggen.py``: what the hour
figure's replay is made of) with the default config, and the four-wheel ECU's
``car_dry_to_wet`` log (60 s, RAV4 layout) with the RAV4 map and the compact SUV (the vehicle
section's replay). The best user+sys CPU time of each is kept (CPU rather than wall time: the
machine is shared; the command's start-up included) and every replay's output must equal the
full build's byte for byte. docs/performance.md ("What is compiled and why") reads the figures.
"""

from __future__ import annotations

import argparse
import json
import os
import re
import resource
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from benchmarks.common import ROOT  # noqa: E402
from benchmarks.loggen import write_log  # noqa: E402
from benchmarks.vehicle_bench import SIGNAL_MAP, VEHICLE, ecu_log  # noqa: E402
from roadest_can.buildinfo import (  # noqa: E402
    COMPILED_MODULES,
    KERNEL_MODULES,
    PER_FRAME_MODULES,
)

GATE_CHECKS = (
    "roadest_can.protocol.counter",
    "roadest_can.protocol.freshness",
    "roadest_can.protocol.e2e",
    "roadest_can.protocol.checksum",
    "roadest_can.gateway.inputs",
)
REPLAY_LOOP = ("roadest_can.replay",)
CORE = ("roadest_can.gateway.core",)
#: the vehicle mode's core and estimator (its gate subclasses the compiled FrameGate of
#: protocol/frame_rules.py: mypyc lets no interpreted class inherit from a compiled one, so it
#: is compiled exactly when the frame rules are)
VEHICLE_CORE = ("roadest_can.gateway.vehicle_core", "roadest_can.vehicle.estimator")
#: the one-wheel estimators' per-sample modules
ESTIMATORS = tuple(m for m in PER_FRAME_MODULES if m.startswith("roadest_can.estimators."))


def _without(*groups: tuple[str, ...]) -> tuple[str, ...]:
    left_out = {m for group in groups for m in group}
    return tuple(m for m in COMPILED_MODULES if m not in left_out)


SETS: dict[str, tuple[str, ...]] = {
    "as built (buildinfo.COMPILED_MODULES)": COMPILED_MODULES,
    "without replay's loop": _without(REPLAY_LOOP),
    "without the gate's checks (counter, freshness, E2E, CRC, inputs)": _without(GATE_CHECKS),
    "without the core": _without(CORE),
    "without the vehicle mode's core and estimator": _without(VEHICLE_CORE),
    "without replay's loop and the gate's checks": _without(REPLAY_LOOP, GATE_CHECKS),
    "the kernels, the frame, the core and the one-wheel estimators": (
        *KERNEL_MODULES,
        "roadest_can.frame",
        *CORE,
        *ESTIMATORS,
    ),
    "the kernels and the frame only": (*KERNEL_MODULES, "roadest_can.frame"),
    "nothing (interpreted)": (),
}
REPEATS = 3


def _build(modules: tuple[str, ...], where: Path) -> Path:
    for name in ("roadest_can", "configs", "dbc"):
        shutil.copytree(
            ROOT / name, where / name, ignore=shutil.ignore_patterns("*.so", "__pycache__")
        )
    for name in ("setup.py", "mypyc.ini", "pyproject.toml", "README.md"):
        shutil.copy2(ROOT / name, where / name)
    info = where / "roadest_can" / "buildinfo.py"
    listed = "".join(f"{m!r}, " for m in modules)
    text, n = re.subn(
        r"^COMPILED_MODULES: tuple\[str, \.\.\.\] = .*$",
        f"COMPILED_MODULES: tuple[str, ...] = ({listed})",
        info.read_text(),
        flags=re.M,
    )
    assert n == 1, "buildinfo.COMPILED_MODULES not found"
    info.write_text(text)
    env = dict(os.environ, ROADEST_CAN_COMPILE="1" if modules else "0")
    if modules:
        subprocess.run(
            [sys.executable, "setup.py", "--quiet", "build_ext", "--inplace"],
            cwd=where, env=env, check=True, capture_output=True,
        )  # fmt: skip
    return where


def _replay_cpu_s(tree: Path, log: Path, out: Path, *flags: str) -> float:
    env = dict(os.environ, PYTHONPATH=str(tree), ROADEST_CAN_DATA=str(tree))
    cmd = [sys.executable, "-m", "roadest_can", "replay", str(log), "--out", str(out), "--quiet"]
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    subprocess.run([*cmd, *flags], cwd=tempfile.gettempdir(), env=env, check=True)
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    return (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)


#: the two replays of each set: (name, flags of ``roadest-can replay``)
REPLAYS = {
    "one_wheel": (),
    "car": ("--signal-map", str(ROOT / SIGNAL_MAP), "--vehicle", VEHICLE),
}


def run(quick: bool, seconds: float | None = None) -> dict[str, object]:
    """The ``compile`` section of ``benchmarks/run.py`` (quick: a 12 s log, the car_hil log)."""
    seconds = seconds if seconds is not None else (12.0 if quick else 600.0)
    results: dict[str, object] = {"log_s": seconds, "repeats": REPEATS, "sets": {}}
    with tempfile.TemporaryDirectory(prefix="roadest-compile-sets-") as tmp:
        work = Path(tmp)
        logs = {"one_wheel": work / "bench.log", "car": work / "car.log"}
        results["log"] = write_log(logs["one_wheel"], seconds)
        car_scenario = "car_hil" if quick else "car_dry_to_wet"
        results["car_log"] = {"scenario": car_scenario, **ecu_log(car_scenario, logs["car"])}
        results["car_log_s"] = _log_span_s(logs["car"])
        trees = {}
        for k, (label, modules) in enumerate(SETS.items()):
            trees[label] = _build(modules, work / f"set{k}")
        reference: dict[str, bytes] = {}
        best: dict[tuple[str, str], float] = {}
        for _ in range(REPEATS):  # interleaved: each round replays every set once
            for k, (label, tree) in enumerate(trees.items()):
                for name, flags in REPLAYS.items():
                    out = work / f"out{k}-{name}.log"
                    cpu = _replay_cpu_s(tree, logs[name], out, *flags)
                    best[label, name] = min(best.get((label, name), float("inf")), cpu)
                    data = out.read_bytes()
                    if reference.setdefault(name, data) != data:
                        raise SystemExit(
                            f"{name} replay of {label!r} differs from the full build's"
                        )
        full = next(iter(SETS))
        for label, modules in SETS.items():
            results["sets"][label] = {  # type: ignore[index]
                "modules": len(modules),
                "replay_cpu_s": round(best[label, "one_wheel"], 3),
                "ratio_to_as_built": round(best[label, "one_wheel"] / best[full, "one_wheel"], 2),
                "car_replay_cpu_s": round(best[label, "car"], 3),
                "car_ratio_to_as_built": round(best[label, "car"] / best[full, "car"], 2),
            }
    return results


def _log_span_s(log: Path) -> float:
    from roadest_can.canlog import iter_log

    times = [frame.timestamp for frame in iter_log(log)]
    return max(times) - min(times)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=600.0, help="log length (s of data)")
    args = parser.parse_args(argv)
    print(json.dumps(run(False, args.seconds), indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
