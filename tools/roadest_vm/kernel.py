"""The guest kernel: a stock Debian ``linux-image-*`` package, downloaded and unpacked in the cache.

The package name is resolved at run time from the ``linux-image-amd64`` metapackage (its version
changes with Debian point releases), fetched with ``apt-get download`` and unpacked with ``dpkg -x``
into a temporary directory (the host's ``/boot`` is never touched). Only the ``vmlinuz`` and the
modules the guest loads are kept, with their dependencies, read from each module's ``.modinfo``
ELF section (the package carries no ``modules.dep``; ``depmod`` runs in its postinst).
"""

from __future__ import annotations

import logging
import re
import shutil
import struct
import subprocess
import tempfile
from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass
from pathlib import Path

from roadest_vm.cache import digest
from roadest_vm.errors import VmError

log = logging.getLogger(__name__)

METAPACKAGE = "linux-image-amd64"
#: Modules the guest loads before its chroot: virtio + 9p for the shared root, overlay for the
#: writable layer on top, and the SocketCAN stack with the virtual CAN driver.
GUEST_MODULES = (
    "virtio_pci",
    "9pnet_virtio",
    "9p",
    "overlay",
    "can",
    "can_raw",
    "can_bcm",
    "can_gw",
    "can_dev",
    "vcan",
)

Runner = Callable[..., subprocess.CompletedProcess[str]]


@dataclass(frozen=True)
class Kernel:
    """An unpacked guest kernel in the cache."""

    version: str  #: e.g. ``6.1.0-58-amd64``
    vmlinuz: Path
    #: module files in load order (dependencies first)
    modules: tuple[Path, ...]


def module_name(path: str | Path) -> str:
    """Kernel module name of a file: ``.../can-raw.ko`` -> ``can_raw``."""
    name = Path(path).name
    for suffix in (".ko.xz", ".ko.gz", ".ko.zst", ".ko"):
        if name.endswith(suffix):
            name = name[: -len(suffix)]
            break
    return name.replace("-", "_")


def parse_apt_depends(text: str, metapackage: str = METAPACKAGE) -> str:
    """The ``linux-image-<version>`` package that ``apt-cache depends <metapackage>`` names."""
    for line in text.splitlines():
        m = re.match(r"\s*\|?Depends:\s*(linux-image-\S+)", line)
        if m and m.group(1) != metapackage and not m.group(1).startswith("<"):
            return m.group(1)
    raise VmError(f"apt-cache depends {metapackage}: no linux-image-<version> in:\n{text}")


def kernel_version(package: str) -> str:
    """``linux-image-6.1.0-58-amd64`` -> ``6.1.0-58-amd64``."""
    prefix = "linux-image-"
    if not package.startswith(prefix) or len(package) == len(prefix):
        raise VmError(f"{package!r} is not a linux-image-<version> package")
    return package[len(prefix) :]


def resolve_package(run: Runner = subprocess.run) -> str:
    try:
        done = run(
            ["apt-cache", "depends", METAPACKAGE], capture_output=True, text=True, check=False
        )
    except OSError as exc:
        raise VmError(f"cannot run apt-cache (a Debian host is needed for the VM): {exc}") from exc
    if done.returncode != 0:
        raise VmError(
            f"apt-cache depends {METAPACKAGE} failed (run apt-get update?): {done.stderr.strip()}"
        )
    return parse_apt_depends(done.stdout)


def download(package: str, debs_dir: Path, run: Runner = subprocess.run) -> Path:
    """The package's ``.deb`` in ``debs_dir``, fetched with ``apt-get download`` unless cached."""
    cached = sorted(debs_dir.glob(f"{package}_*.deb"))
    if cached:
        return cached[-1]
    debs_dir.mkdir(parents=True, exist_ok=True)
    log.info("downloading %s into %s", package, debs_dir)
    done = run(
        ["apt-get", "download", package],
        cwd=debs_dir,
        capture_output=True,
        text=True,
        check=False,
    )
    cached = sorted(debs_dir.glob(f"{package}_*.deb"))
    if done.returncode != 0 or not cached:
        raise VmError(f"apt-get download {package} failed: {done.stderr.strip()}")
    return cached[-1]


def read_modinfo(data: bytes) -> dict[str, str]:
    """The ``key=value`` strings of an ELF64 kernel module's ``.modinfo`` section."""
    if data[:4] != b"\x7fELF" or data[4] != 2 or data[5] != 1:
        raise VmError("not a little-endian ELF64 kernel module")
    shoff = struct.unpack_from("<Q", data, 0x28)[0]
    shentsize, shnum, shstrndx = struct.unpack_from("<HHH", data, 0x3A)

    def section(index: int) -> tuple[int, int, int]:  # (name offset, file offset, size)
        base = shoff + index * shentsize
        name = struct.unpack_from("<I", data, base)[0]
        offset, size = struct.unpack_from("<QQ", data, base + 0x18)
        return name, offset, size

    _, str_off, _ = section(shstrndx)
    for i in range(shnum):
        name_off, offset, size = section(i)
        end = data.index(b"\0", str_off + name_off)
        if data[str_off + name_off : end] == b".modinfo":
            info: dict[str, str] = {}
            for entry in data[offset : offset + size].split(b"\0"):
                key, sep, value = entry.decode("utf-8", "replace").partition("=")
                if sep:
                    info.setdefault(key, value)
            return info
    return {}


def module_dependencies(path: Path) -> list[str]:
    """Names of the modules ``path`` depends on (uncompressed ``.ko`` only)."""
    if path.suffix != ".ko":
        raise VmError(f"{path}: compressed kernel modules are not supported")
    depends = read_modinfo(path.read_bytes()).get("depends", "")
    return [module_name(d) for d in depends.split(",") if d]


def load_order(
    wanted: Iterable[str],
    available: Mapping[str, Path],
    builtin: Iterable[str],
    depends_of: Callable[[Path], list[str]] = module_dependencies,
) -> list[Path]:
    """Module files to insmod, dependencies before dependants; built-in modules are left out."""
    builtin_names = set(builtin)
    order: list[Path] = []
    done: set[str] = set()

    def visit(name: str, chain: tuple[str, ...]) -> None:
        if name in done or name in builtin_names:
            return
        if name in chain:
            raise VmError(f"kernel module dependency cycle: {' -> '.join((*chain, name))}")
        if name not in available:
            raise VmError(f"kernel module {name!r} (needed by {chain or 'the guest'}) not found")
        path = available[name]
        for dep in depends_of(path):
            visit(dep, (*chain, name))
        done.add(name)
        order.append(path)

    for name in wanted:
        visit(module_name(name), ())
    return order


def prepare(cache: Path, run: Runner = subprocess.run) -> Kernel:
    """Resolve, download and unpack the guest kernel into ``cache`` (reused when already there)."""
    package = resolve_package(run)
    version = kernel_version(package)
    dest = cache / f"kernel-{version}-{digest(GUEST_MODULES)}"
    order_file = dest / "modules.load"
    if not order_file.is_file():
        deb = download(package, cache / "debs", run)
        _unpack(deb, version, dest, run)
    names = order_file.read_text().split()
    return Kernel(version, dest / "vmlinuz", tuple(dest / "modules" / n for n in names))


def _unpack(deb: Path, version: str, dest: Path, run: Runner) -> None:
    log.info("unpacking %s", deb.name)
    with tempfile.TemporaryDirectory(dir=dest.parent, prefix=".unpack-") as tmp:
        root = Path(tmp) / "root"
        done = run(["dpkg", "-x", str(deb), str(root)], capture_output=True, text=True, check=False)
        if done.returncode != 0:
            raise VmError(f"dpkg -x {deb} failed: {done.stderr.strip()}")
        vmlinuz = root / "boot" / f"vmlinuz-{version}"
        mod_root = root / "lib" / "modules" / version
        if not vmlinuz.is_file() or not mod_root.is_dir():
            raise VmError(f"{deb.name}: no boot/vmlinuz-{version} or lib/modules/{version}")
        available = {module_name(p): p for p in mod_root.rglob("*.ko*")}
        builtin_file = mod_root / "modules.builtin"
        builtin = builtin_file.read_text().split() if builtin_file.is_file() else []
        order = load_order(GUEST_MODULES, available, (module_name(b) for b in builtin))
        staging = Path(tmp) / "kernel"
        (staging / "modules").mkdir(parents=True)
        shutil.copy2(vmlinuz, staging / "vmlinuz")
        for path in order:
            shutil.copy2(path, staging / "modules" / path.name)
        (staging / "modules.load").write_text("".join(f"{p.name}\n" for p in order))
        staging.rename(dest)
