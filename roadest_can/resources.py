"""Where the project's data files live: the DBC, the vehicle parameters, scenarios, K_I table.

The canonical files are in the checkout (``dbc/`` and ``configs/``); a built wheel carries a copy
of both as package resources under ``roadest_can/data/`` (``setup.py`` copies them at build time),
found through :mod:`importlib.resources`, so an installed package needs no environment variable.
Looked for, in order:

1. ``ROADEST_CAN_DATA``: a directory with the same ``dbc/`` and ``configs/`` layout, if set;
2. the package resources ``roadest_can/data`` (an installed wheel);
3. the checkout the package runs from (an editable install, the tests);
4. ``/usr/share/roadest-can`` (a distribution package).
"""

from __future__ import annotations

import os
from importlib import resources as importlib_resources
from pathlib import Path

from roadest_can.errors import ConfigError

ENV_VAR = "ROADEST_CAN_DATA"
#: the package resource directory a wheel carries (``roadest_can/data/{dbc,configs}``)
PACKAGE_DATA = "data"
#: the top-level data directories, copied into :data:`PACKAGE_DATA` when a wheel is built
DATA_DIRS = ("dbc", "configs")
_CHECKOUT = Path(__file__).resolve().parent.parent


def packaged_root() -> Path | None:
    """``roadest_can/data`` of this installation, if it carries the data files (a wheel)."""
    root = importlib_resources.files(__package__ or "roadest_can") / PACKAGE_DATA
    # A wheel is installed as plain files, so the traversable is a real directory.
    if isinstance(root, Path) and (root / "configs").is_dir():
        return root
    return None


def data_root() -> Path:
    """The directory holding ``dbc/`` and ``configs/``."""
    env = os.environ.get(ENV_VAR)
    candidates = [Path(env)] if env else []
    packaged = packaged_root()
    candidates += [packaged] if packaged is not None else []
    candidates += [_CHECKOUT, Path("/usr/share/roadest-can")]
    for root in candidates:
        if (root / "configs").is_dir():
            return root
    raise ConfigError(
        ENV_VAR, "data directory", f"no configs/ under any of {[str(c) for c in candidates]}"
    )


def data_path(relative: str | os.PathLike[str]) -> Path:
    """``data_path("configs/vehicle.yaml")``, ``data_path("dbc/roadest.dbc")``."""
    path = data_root() / relative
    if not path.exists():
        raise ConfigError(path, "file", "not found")
    return path


def config_path(name: str) -> Path:
    """A file in ``configs/``: ``config_path("vehicle.yaml")``."""
    return data_path(Path("configs") / name)


def scenario_path(name_or_path: str | os.PathLike[str]) -> Path:
    """A scenario given as a path, or by name (``"paper"``) from ``configs/scenarios/``."""
    path = Path(name_or_path)
    if path.suffix in (".yaml", ".yml"):
        if not path.exists():
            raise ConfigError(path, "scenario", "file not found")
        return path
    return data_path(Path("configs") / "scenarios" / f"{path.stem}.yaml")


def dbc_path(name: str = "roadest.dbc") -> Path:
    return data_path(Path("dbc") / name)
