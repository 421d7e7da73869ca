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


def named_or_path(name_or_path: str | os.PathLike[str], folder: str, what: str) -> Path:
    """A YAML file given as a path, or by name from ``configs/<folder>/``.

    A path is what ends in ``.yaml``/``.yml`` or holds a directory separator; a bare word is a
    name, unless ``configs/<folder>/`` has no such name and the word is a file or directory
    here. A path that is missing or a directory is a ConfigError naming that path (not the
    ``configs/<folder>/<name>.yaml`` it is not)."""
    text = os.fspath(name_or_path)
    path = Path(text)
    named = data_root() / "configs" / folder / f"{path.name}.yaml"
    as_path = path.suffix in (".yaml", ".yml") or os.sep in text
    if as_path or (not named.exists() and (path.exists() or path.is_symlink())):
        try:
            path.stat()
        except FileNotFoundError:
            raise ConfigError(path, what, "file not found") from None
        except OSError as exc:
            raise ConfigError(path, what, exc.strerror or str(exc)) from None
        if path.is_dir():
            raise ConfigError(
                path, what, f"is a directory: give a YAML file or a name in configs/{folder}/"
            )
        return path
    if not named.exists():
        raise ConfigError(named, "file", "not found")
    return named


def scenario_path(name_or_path: str | os.PathLike[str]) -> Path:
    """A scenario given as a path, or by name (``"paper"``) from ``configs/scenarios/``."""
    return named_or_path(name_or_path, "scenarios", "scenario")


def dbc_path(name: str = "roadest.dbc") -> Path:
    return data_path(Path("dbc") / name)
