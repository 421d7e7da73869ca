"""Which modules are compiled with mypyc, and whether this process runs them compiled.

The numeric kernels (``roadest_can/kernels/``) and the per-frame path around them (the frame,
the input gate, the core's tick, the two EKFs) are plain, fully typed Python that ``setup.py``
compiles with mypyc into C extensions when the package is built (``ROADEST_CAN_COMPILE``:
``auto``, the default, compiles when a C compiler and the Python headers are present; ``1``
requires it; ``0`` builds pure Python). The source stays the reference:
the same ``.py`` files run interpreted give byte-identical output (``tests/bench/`` and ``make
bench`` compare both). This module imports nothing but the standard library: ``setup.py`` reads
:data:`COMPILED_MODULES` before any dependency is installed.
"""

from __future__ import annotations

import hashlib
import importlib.machinery
import importlib.util
import json
import shutil
import sys
from pathlib import Path

#: the numeric kernels: the LuGre model, the substep propagation, the Joseph update, the frame
#: unpacker and the candump line parser (roadest_can/kernels/)
KERNEL_MODULES: tuple[str, ...] = (
    "roadest_can.kernels.lugre",
    "roadest_can.kernels.propagate",
    "roadest_can.kernels.covariance",
    "roadest_can.kernels.unpack",
    "roadest_can.kernels.candump",
)

#: the per-frame path around the kernels, compiled too because interpreted it costs the replay
#: target (docs/performance.md, "What is compiled and why"): the frame type, replay's loop over
#: the frames, the input gate with its checks (the frame rules both gates share, their reject
#: reasons), the core's tick and the two EKFs' per-sample logic (and what they share)
PER_FRAME_MODULES: tuple[str, ...] = (
    "roadest_can.frame",
    "roadest_can.replay",
    "roadest_can.protocol.checksum",
    "roadest_can.protocol.counter",
    "roadest_can.protocol.freshness",
    "roadest_can.protocol.e2e",
    "roadest_can.protocol.reject",
    "roadest_can.protocol.frame_rules",
    "roadest_can.protocol.gate",
    "roadest_can.gateway.inputs",
    "roadest_can.gateway.core",
    "roadest_can.estimators.base",
    "roadest_can.estimators.wheel_ekf",
    "roadest_can.estimators.pi_ekf",
    "roadest_can.estimators.change_ekf",
    "roadest_can.estimators.innovation",
    "roadest_can.estimators.consistency",
)

#: the vehicle mode's per-frame path (a car log's replay; docs/vehicle.md, "Speed") and the
#: encoder of the outputs (two or three frames every 10 ms of a car log: a fifth of its replay
#: interpreted, docs/performance.md)
VEHICLE_MODULES: tuple[str, ...] = (
    "roadest_can.protocol.vehicle_gate",
    "roadest_can.gateway.vehicle_core",
    "roadest_can.vehicle.estimator",
    "roadest_can.protocol.codec",
)

#: modules compiled by mypyc (dotted names; setup.py turns them into paths)
COMPILED_MODULES: tuple[str, ...] = KERNEL_MODULES + PER_FRAME_MODULES + VEHICLE_MODULES

#: written by setup.py next to this module when it compiles: {module: sha256 of its source}
MANIFEST = "_compiled_sources.json"

_EXTENSION_SUFFIXES = tuple(importlib.machinery.EXTENSION_SUFFIXES)


def is_compiled(module_name: str) -> bool:
    """True when importing ``module_name`` loads (or loaded) a C extension. Finds the module
    without running it: only its parent packages are imported."""
    module = sys.modules.get(module_name)
    origin = getattr(module, "__file__", None) if module is not None else None
    if origin is None:
        spec = importlib.util.find_spec(module_name)
        origin = spec.origin if spec is not None else None
    return str(origin or "").endswith(_EXTENSION_SUFFIXES)


def compiled_modules() -> dict[str, bool]:
    """``{module: compiled?}`` for every module of :data:`COMPILED_MODULES`."""
    return {name: is_compiled(name) for name in COMPILED_MODULES}


def source_digest(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def stale_extensions() -> list[str]:
    """Compiled modules whose ``.py`` changed since the build (an in-place build that was not
    redone after an edit: the extension, not the edit, would run). The build records each
    source's digest in :data:`MANIFEST`."""
    package = Path(__file__).resolve().parent
    manifest = package / MANIFEST
    built = json.loads(manifest.read_text()) if manifest.exists() else {}
    stale = []
    for name, compiled in compiled_modules().items():
        source = package.parent / (name.replace(".", "/") + ".py")
        if compiled and source.exists() and built.get(name) != source_digest(source):
            stale.append(name)
    return stale


def interpreted_copy(dest: Path) -> Path:
    """Copy this package's sources, without any extension module, to ``dest/roadest_can`` and
    return ``dest``: with ``PYTHONPATH=dest`` a process runs the reference, interpreted path
    (the data files are found through ``ROADEST_CAN_DATA``; see :mod:`roadest_can.resources`)."""
    package = Path(__file__).resolve().parent
    target = dest / package.name
    shutil.copytree(
        package,
        target,
        ignore=shutil.ignore_patterns("*.so", "*.pyd", "__pycache__", "*.c", "*.h"),
        dirs_exist_ok=False,
    )
    return dest
