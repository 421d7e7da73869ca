"""Build: metadata in pyproject.toml; this file adds the mypyc-compiled hot path and the data.

The data files (``dbc/`` and ``configs/`` at the top of the checkout, their single source) are
copied into the built package as ``roadest_can/data/`` (``roadest_can.resources`` finds them there
through ``importlib.resources``), so a wheel runs anywhere without ``ROADEST_CAN_DATA``.

``ROADEST_CAN_COMPILE`` = ``auto`` (default: compile when a C compiler and the Python headers are
present, else build pure Python with a warning), ``1`` (compile or fail), ``0`` (pure Python).
The list of compiled modules is ``roadest_can/buildinfo.py``; mypyc reads ``mypyc.ini``.
"""

from __future__ import annotations

import json
import os
import shutil
import sys
import sysconfig
import warnings
from pathlib import Path
from typing import Any

from setuptools import setup
from setuptools.command.build_py import build_py

HERE = Path(__file__).resolve().parent


def _buildinfo() -> dict[str, Any]:
    """roadest_can/buildinfo.py run on its own (it imports only the standard library)."""
    namespace: dict[str, Any] = {}
    source = (HERE / "roadest_can" / "buildinfo.py").read_text()
    exec(compile(source, "roadest_can/buildinfo.py", "exec"), namespace)  # noqa: S102 - own file
    return namespace


def _can_compile() -> tuple[bool, str]:
    compiler = (sysconfig.get_config_var("CC") or "cc").split()[0]
    if shutil.which(compiler) is None:
        return False, f"no C compiler ({compiler})"
    if not (Path(sysconfig.get_paths()["include"]) / "Python.h").exists():
        return False, "no Python.h (install the python3-dev package)"
    return True, ""


def _ext_modules() -> list:
    mode = os.environ.get("ROADEST_CAN_COMPILE", "auto").strip().lower()
    if mode not in {"auto", "1", "0"}:
        sys.exit(f"ROADEST_CAN_COMPILE must be auto, 1 or 0, not {mode!r}")
    if mode == "0":
        return []
    ok, why = _can_compile()
    if not ok:
        if mode == "1":
            sys.exit(f"ROADEST_CAN_COMPILE=1 but {why}")
        warnings.warn(
            f"roadest-can: building pure Python ({why}); replay runs about 2.5x slower",
            stacklevel=1,
        )
        return []
    from mypyc.build import mypycify

    info = _buildinfo()
    modules = info["COMPILED_MODULES"]
    paths = [str(Path(*name.split(".")).with_suffix(".py")) for name in modules]
    # what was compiled, for roadest_can.buildinfo.stale_extensions
    digests = {
        name: info["source_digest"](HERE / path) for name, path in zip(modules, paths, strict=True)
    }
    (HERE / "roadest_can" / info["MANIFEST"]).write_text(json.dumps(digests, indent=1))
    return mypycify(
        ["--config-file", "mypyc.ini", "--no-site-packages", *paths],
        opt_level="3",
        group_name="roadest_can._native",  # the shared library, inside the package
    )


class BuildPyWithData(build_py):
    """``build_py`` that also copies ``dbc/`` and ``configs/`` into ``roadest_can/data/``."""

    def run(self) -> None:
        super().run()
        if self.editable_mode:  # an editable install reads them from the checkout
            return
        target = Path(self.build_lib) / "roadest_can" / "data"
        shutil.rmtree(target, ignore_errors=True)  # no file deleted from the checkout lingers
        for name in ("dbc", "configs"):  # roadest_can.resources.DATA_DIRS
            source = HERE / name
            if not (source / ".").is_dir():
                sys.exit(f"roadest-can: {source} missing; build from a checkout or its sdist")
            shutil.copytree(source, target / name, dirs_exist_ok=True)


setup(ext_modules=_ext_modules(), cmdclass={"build_py": BuildPyWithData})
