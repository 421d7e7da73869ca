"""Where the VM's downloads and built images live (outside git), and a lock for building them.

``$ROADEST_VM_CACHE`` if set; else ``vm-cache/`` at the root of a checkout (ignored by git); else
``$XDG_CACHE_HOME/roadest-can/vm`` (``~/.cache/roadest-can/vm``). Every built artefact is keyed on
the kernel version and a digest of what went into it, so a Debian point release or a change of the
guest init builds a new one next to the old.
"""

from __future__ import annotations

import contextlib
import fcntl
import hashlib
import os
from collections.abc import Iterable, Iterator
from pathlib import Path

ENV_VAR = "ROADEST_VM_CACHE"
_CHECKOUT = Path(__file__).resolve().parent.parent.parent


def cache_dir(environ: dict[str, str] | None = None) -> Path:
    """The cache directory (not created here)."""
    env = os.environ if environ is None else environ
    if env.get(ENV_VAR):
        return Path(env[ENV_VAR])
    if (_CHECKOUT / ".git").exists() and (_CHECKOUT / "pyproject.toml").is_file():
        return _CHECKOUT / "vm-cache"
    xdg = env.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    return Path(xdg) / "roadest-can" / "vm"


def digest(parts: Iterable[bytes | str]) -> str:
    """A short, stable digest of the parts (length-prefixed, so ``["ab", "c"] != ["a", "bc"]``)."""
    h = hashlib.sha256()
    for part in parts:
        data = part.encode() if isinstance(part, str) else part
        h.update(len(data).to_bytes(8, "little"))
        h.update(data)
    return h.hexdigest()[:16]


def file_digest(path: Path) -> str:
    h = hashlib.sha256()
    with path.open("rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


@contextlib.contextmanager
def locked(directory: Path) -> Iterator[None]:
    """Hold an exclusive lock on ``directory`` (several test sessions may build at once)."""
    directory.mkdir(parents=True, exist_ok=True)
    with (directory / ".lock").open("w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        try:
            yield
        finally:
            fcntl.flock(lock, fcntl.LOCK_UN)
