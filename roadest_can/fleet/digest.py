"""Digests that decide whether a log's outputs are current: of the input, and of the config.

The config digest covers what a replay's output depends on besides the log: the gateway config
as loaded (minus where it was loaded from and the daemon-only state section), every file it names
(vehicle parameters, signal map, and the DBC a signal map names in turn), the default vehicle
parameters, the vehicle profile named by ``--vehicle`` and the K_I table when the config uses
them, and the software version.
"""

from __future__ import annotations

import contextlib
import hashlib
import json
import os
import stat
from pathlib import Path
from typing import Any

import yaml

from roadest_can import __version__
from roadest_can.errors import InputFileError, RoadestError
from roadest_can.estimators.config import EstimatorConfig
from roadest_can.gateway.config import GatewayConfig
from roadest_can.resources import config_path
from roadest_can.typed_config import as_mapping
from roadest_can.vehicle.profile import vehicle_profile_path

CHUNK_BYTES = 1 << 20


def file_digest(path: str | Path) -> str:
    """sha256 of a regular file's bytes, hex; anything else (a device, a FIFO: read without
    end, or never) is an :class:`InputFileError` naming it."""
    digest = hashlib.sha256()
    fd = os.open(path, os.O_RDONLY | os.O_NONBLOCK)
    with os.fdopen(fd, "rb") as file:
        if not stat.S_ISREG(os.fstat(fd).st_mode):
            raise InputFileError(path, "not a regular file")
        while chunk := file.read(CHUNK_BYTES):
            digest.update(chunk)
    return digest.hexdigest()


def _named_files(value: Any, base: Path, seen: set[Path]) -> None:
    """Add to ``seen`` every existing file a string in ``value`` names (relative to ``base``),
    following YAML files (a signal map names its DBC relative to itself)."""
    if isinstance(value, dict):
        for item in value.values():
            _named_files(item, base, seen)
    elif isinstance(value, (list, tuple)):
        for item in value:
            _named_files(item, base, seen)
    elif isinstance(value, str) and value and "\n" not in value and len(value) < 4096:
        candidate = Path(value) if Path(value).is_absolute() else base / value
        try:
            is_file = candidate.is_file()
        except OSError:
            return
        if not is_file or candidate.resolve() in seen:
            return
        seen.add(candidate.resolve())
        if candidate.suffix.lower() in (".yaml", ".yml"):
            try:
                nested = yaml.safe_load(candidate.read_text())
            except (OSError, yaml.YAMLError):
                return
            _named_files(nested, candidate.parent, seen)


def config_digest(config: GatewayConfig) -> str:
    """sha256 (hex) of everything besides the log that a replay's output depends on."""
    mapping = as_mapping(config)
    source = mapping.pop("source")
    mapping.pop("state")
    base = Path(source).parent if not source.startswith("<") else Path.cwd()
    files: set[Path] = set()
    _named_files(mapping, base, files)
    estimator = config.estimator
    ki_table = (
        estimator.pi_ekf.ki_table if isinstance(estimator, EstimatorConfig) else "ki_table.yaml"
    )
    defaults = [config_path(ki_table)]
    if config.vehicle is not None and not config.vehicle.endswith((".yaml", ".yml")):
        with contextlib.suppress(RoadestError, OSError):  # a profile by name (--vehicle)
            defaults.append(vehicle_profile_path(config.vehicle))
    if config.vehicle is None:
        defaults.append(config_path("vehicle.yaml"))
    files.update(p.resolve() for p in defaults if p.is_file())
    digest = hashlib.sha256()
    digest.update(json.dumps(mapping, sort_keys=True, default=str).encode())
    digest.update(__version__.encode())
    for path in sorted(files):
        digest.update(path.name.encode())
        digest.update(file_digest(path).encode())
    return digest.hexdigest()
