"""The estimator's theta and covariance saved across restarts, written atomically."""

from __future__ import annotations

import json
import logging
import math
import os
import tempfile
from pathlib import Path
from typing import Any

log = logging.getLogger(__name__)

FORMAT_VERSION = 1


def save_state(path: Path, snapshot: dict[str, Any], saved_at_s: float) -> None:
    """Write ``snapshot`` as JSON via a temporary file and ``os.replace`` (never half-written).

    A path that exists and is not a regular file (``/dev/null`` in a config) is refused with
    ``ValueError``: the rename would replace the device node."""
    if path.exists() and not path.is_file():
        raise ValueError(f"{path} is not a regular file")
    path.parent.mkdir(parents=True, exist_ok=True)
    document = {"format": FORMAT_VERSION, "saved_at_s": saved_at_s, "estimator": snapshot}
    fd, tmp = tempfile.mkstemp(prefix=path.name, suffix=".tmp", dir=path.parent)
    try:
        with os.fdopen(fd, "w") as file:
            json.dump(document, file, indent=1, allow_nan=False)
            file.flush()
            os.fsync(file.fileno())
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


#: bytes; far more than any snapshot: what is read of a state file at most
MAX_STATE_BYTES = 1 << 20


def load_state(path: Path) -> dict[str, Any] | None:
    """The saved estimator snapshot, or ``None`` (logged) when absent or unusable."""
    try:
        with path.open("rb") as handle:  # a state file is small: never read a device to its end
            document = json.loads(handle.read(MAX_STATE_BYTES).decode("utf-8"))
    except FileNotFoundError:
        return None
    except (OSError, ValueError) as exc:
        log.warning("ignoring state file %s: %s", path, exc)
        return None
    if not isinstance(document, dict) or document.get("format") != FORMAT_VERSION:
        log.warning("ignoring state file %s: unknown format", path)
        return None
    snapshot = document.get("estimator")
    if not isinstance(snapshot, dict):
        log.warning("ignoring state file %s: no estimator snapshot", path)
        return None
    theta = snapshot.get("theta")
    if not isinstance(theta, (int, float)) or not math.isfinite(theta):
        log.warning("ignoring state file %s: theta %r is not a finite number", path, theta)
        return None
    return snapshot
