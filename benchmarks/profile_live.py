"""Where the live loop thread's CPU goes: perf samples of one live run, by shared object and by
compiled function.

Compiled code has no Python frames, so this samples the gateway's loop thread with perf
(``cpu-clock``, which works without hardware counters; DWARF call graphs, since libpython has no
frame pointers) during one main live run (``live_bench.run_once``, ``bus.receive: loop`` unless
asked), and counts the samples by the shared object they fell in, and by the compiled functions
on their stack (inclusive: a function with what it calls, python-can's code included)
(docs/performance.md)::

    .venv/bin/python benchmarks/profile_live.py [--seconds 8] [--receive loop|thread]

Needs ``perf`` (Debian's linux-perf). perf's own sampling adds to the CPU share it reports.
"""

from __future__ import annotations

import argparse
import collections
import json
import os
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))


def child(seconds: float, receive: str) -> None:
    from benchmarks import live_bench

    result = live_bench.run_once(seconds, 0.0, listen=True, tag="profile", receive=receive)
    print(json.dumps(result))


def samples(perf_data: Path, tid: int) -> list[list[tuple[str, str]]]:
    """The call stacks of thread ``tid``, leaf first, as (function, shared object) pairs."""
    script = subprocess.run(
        ["perf", "script", "-i", str(perf_data), "--tid", str(tid), "-F", "ip,sym,dso"],
        capture_output=True, text=True, check=True,
    )  # fmt: skip
    stacks = []
    for block in script.stdout.split("\n\n"):
        frames = []
        for line in block.strip().splitlines():
            parts = line.split(None, 1)  # "<ip> <sym>+<off> (<dso>)"
            if len(parts) == 2 and " (" in parts[1]:
                sym, dso = parts[1].rsplit(" (", 1)
                frames.append((sym.split("+")[0], Path(dso.rstrip(")")).name))
        if frames:
            stacks.append(frames)
    return stacks


def tally(stacks: list[list[tuple[str, str]]]) -> tuple[collections.Counter[str], ...]:
    by_object: collections.Counter[str] = collections.Counter()
    by_function: collections.Counter[str] = collections.Counter()
    for frames in stacks:
        # perf lists inlined functions as frames of their own, "(inlined)": skip to the object
        by_object[next((dso for _, dso in frames if dso != "inlined"), "inlined")] += 1
        compiled = {sym[len("CPyDef_") :] for sym, _ in frames if sym.startswith("CPyDef_")}
        by_function.update(compiled)
    return by_object, by_function


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=8.0)
    parser.add_argument("--receive", choices=("loop", "thread"), default="loop")
    parser.add_argument("--top", type=int, default=24, help="compiled functions to list")
    parser.add_argument("--child", action="store_true", help=argparse.SUPPRESS)
    args = parser.parse_args(argv)
    if args.child:
        child(args.seconds, args.receive)
        return 0
    if shutil.which("perf") is None:
        print("profile_live: perf not found (apt install linux-perf)", file=sys.stderr)
        return 2
    env = dict(os.environ, OPENBLAS_NUM_THREADS="1", OMP_NUM_THREADS="1")
    with tempfile.TemporaryDirectory() as tmp:
        data = Path(tmp) / "perf.data"
        cmd = ["perf", "record", "-q", "-e", "cpu-clock", "-F", "5000",
               "--call-graph", "dwarf,16384", "-o", str(data),
               sys.executable, str(Path(__file__).resolve()), "--child",
               "--seconds", str(args.seconds), "--receive", args.receive]  # fmt: skip
        done = subprocess.run(cmd, cwd=ROOT, env=env, capture_output=True, text=True, check=True)
        result = json.loads(done.stdout.strip().splitlines()[-1])
        stacks = samples(data, result["threads"]["loop"])
    by_object, by_function = tally(stacks)
    total = len(stacks)
    print(f"loop thread ({args.receive} mode): CPU share {result['cpu_share_loop_thread']:.3f} "
          f"under perf, {total} samples")  # fmt: skip
    print("by shared object (leaf frame):")
    for name, n in by_object.most_common(6):
        print(f"  {100 * n / total:5.1f} %  {name}")
    print("by compiled function (inclusive):")
    for name, n in by_function.most_common(args.top):
        print(f"  {100 * n / total:5.1f} %  {name}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
