"""A replay to profile: warm up on a 12 s log, then replay a 60 s log (both generated).

Compiled code has no Python frames, so profile it with callgrind, which counts instructions per C
function (docs/performance.md)::

    valgrind --tool=callgrind --callgrind-out-file=cg.out \
        .venv/bin/python benchmarks/profile_replay.py
    callgrind_annotate --inclusive=yes cg.out | grep CPyDef_
"""

from __future__ import annotations

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from benchmarks.common import OUT_DIR  # noqa: E402
from benchmarks.loggen import write_log  # noqa: E402
from roadest_can.gateway.config import load_gateway_config  # noqa: E402
from roadest_can.replay import replay  # noqa: E402


def main() -> None:
    OUT_DIR.mkdir(parents=True, exist_ok=True)
    warm, log = OUT_DIR / "profile_warm.log", OUT_DIR / "profile.log"
    write_log(warm, 12.0)
    write_log(log, 60.0)
    config = load_gateway_config()
    replay(warm, OUT_DIR / "profile_warm_out.log", config)  # imports, layouts, caches
    report = replay(log, OUT_DIR / "profile_out.log", config)
    print(report.summary())


if __name__ == "__main__":
    main()
