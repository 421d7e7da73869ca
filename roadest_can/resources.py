"""Where the project's data files live: the DBC, the vehicle parameters, scenarios, K_I table.

The canonical files are in the checkout (``dbc/`` and ``configs/``). An installed copy that is not
a checkout (a wheel in a container) finds them through ``ROADEST_CAN_DATA``, a directory with
the same ``dbc/`` and ``configs/`` layout (the Dockerfile copies them to
``/usr/share/roadest-can``).
"""

from __future__ import annotations

import os
from pathlib import Path

from roadest_can.errors import ConfigError

ENV_VAR = "ROADEST_CAN_DATA"
_CHECKOUT = Path(__file__).resolve().parent.parent


def data_root() -> Path:
    """The directory holding ``dbc/`` and ``configs/``."""
    env = os.environ.get(ENV_VAR)
    candidates = [Path(env)] if env else []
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
