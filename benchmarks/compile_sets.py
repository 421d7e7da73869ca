"""What must be compiled: replay CPU time with smaller sets of compiled modules.

    .venv/bin/python benchmarks/run.py --section compile --out benchmarks/results.json  (~4 min)
    .venv/bin/python benchmarks/compile_sets.py [--seconds 600]        (the same, printed)

For each set below the sources are copied to a temporary directory, built there with only that
set compiled (``setup.py build_ext --inplace`` with ``COMPILED_MODULES`` replaced), and
``roadest-can replay`` of one generated log (the paper scenario tiled, ``benchmarks/loggen.py``)
runs three times in a child process; the best user+sys CPU time is kept (CPU rather than wall
time: the machine is shared) and every replay's output must equal the full build's byte for byte.
docs/performance.md ("What is compiled and why") gives the figures.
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
from roadest_can.buildinfo import COMPILED_MODULES, KERNEL_MODULES  # noqa: E402

GATE_CHECKS = (
    "roadest_can.protocol.counter",
    "roadest_can.protocol.freshness",
    "roadest_can.protocol.e2e",
    "roadest_can.protocol.checksum",
    "roadest_can.gateway.inputs",
)
SETS: dict[str, tuple[str, ...]] = {
    "as built (buildinfo.COMPILED_MODULES)": COMPILED_MODULES,
    "without the core": tuple(m for m in COMPILED_MODULES if m != "roadest_can.gateway.core"),
    "without replay's loop": tuple(m for m in COMPILED_MODULES if m != "roadest_can.replay"),
    "without the gate's checks (counter, freshness, E2E, CRC, inputs)": tuple(
        m for m in COMPILED_MODULES if m not in GATE_CHECKS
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


def _replay_cpu_s(tree: Path, log: Path, out: Path) -> float:
    env = dict(os.environ, PYTHONPATH=str(tree), ROADEST_CAN_DATA=str(tree))
    cmd = [sys.executable, "-m", "roadest_can", "replay", str(log), "--out", str(out), "--quiet"]
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    subprocess.run(cmd, cwd=tempfile.gettempdir(), env=env, check=True)
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    return (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)


def run(quick: bool, seconds: float | None = None) -> dict[str, object]:
    """The ``compile`` section of ``benchmarks/run.py`` (quick: a 12 s log)."""
    seconds = seconds if seconds is not None else (12.0 if quick else 600.0)
    results: dict[str, object] = {"log_s": seconds, "repeats": REPEATS, "sets": {}}
    with tempfile.TemporaryDirectory(prefix="roadest-compile-sets-") as tmp:
        work = Path(tmp)
        log = work / "bench.log"
        results["log"] = write_log(log, seconds)
        trees = {}
        for k, (label, modules) in enumerate(SETS.items()):
            trees[label] = _build(modules, work / f"set{k}")
        reference: bytes | None = None
        best: dict[str, float] = {}
        for _ in range(REPEATS):  # interleaved: each round replays every set once
            for k, (label, tree) in enumerate(trees.items()):
                out = work / f"out{k}.log"
                cpu = _replay_cpu_s(tree, log, out)
                best[label] = min(best.get(label, float("inf")), cpu)
                data = out.read_bytes()
                reference = data if reference is None else reference
                if data != reference:
                    raise SystemExit(f"replay output of {label!r} differs from the full build's")
        full = best[next(iter(SETS))]
        for label, modules in SETS.items():
            results["sets"][label] = {  # type: ignore[index]
                "modules": len(modules),
                "replay_cpu_s": round(best[label], 3),
                "ratio_to_as_built": round(best[label] / full, 2),
            }
    return results


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=600.0, help="log length (s of data)")
    args = parser.parse_args(argv)
    print(json.dumps(run(False, args.seconds), indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
