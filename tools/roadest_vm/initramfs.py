"""The guest's initramfs: a gzip'd ``newc`` cpio archive with static busybox, modules and init.

Written here in Python (deterministic: fixed inode numbers and mtimes) so that no ``cpio`` or
``depmod`` is needed on the host; the module load order is a plain list the init script reads.
"""

from __future__ import annotations

import gzip
import os
import stat
from collections.abc import Iterable
from dataclasses import dataclass
from pathlib import Path

from roadest_vm.cache import digest, file_digest
from roadest_vm.errors import VmError
from roadest_vm.guest import INIT_SCRIPT
from roadest_vm.kernel import Kernel

BUSYBOX = Path("/bin/busybox")
#: busybox applets the init script calls
APPLETS = (
    "sh", "cat", "chroot", "dd", "echo", "insmod", "ip", "ln", "mkdir", "mount", "poweroff",
    "printf", "sleep", "switch_root", "sync", "umount",
)  # fmt: skip
#: bumped when the archive layout changes, so cached archives are rebuilt
FORMAT = "2"


@dataclass(frozen=True)
class Entry:
    """One cpio member: a directory, file, symlink or device node."""

    path: str  #: without a leading slash
    mode: int  #: type and permission bits (``stat.S_IFREG | 0o755``)
    data: bytes = b""  #: file contents, or the symlink target
    rdev: tuple[int, int] = (0, 0)  #: (major, minor) of a device node


def _pad4(n: int) -> bytes:
    return b"\0" * (-n % 4)


def cpio_newc(entries: Iterable[Entry]) -> bytes:
    """The entries as a ``newc`` (SVR4, no CRC) cpio archive, as the kernel's unpacker reads it."""
    out = bytearray()
    members = [*entries, Entry("TRAILER!!!", 0)]
    for ino, e in enumerate(members, start=1):
        name = e.path.encode() + b"\0"
        fields = (
            ino if e.path != "TRAILER!!!" else 0,
            e.mode,
            0,  # uid
            0,  # gid
            2 if stat.S_ISDIR(e.mode) else 1,  # nlink
            0,  # mtime
            len(e.data),
            0,  # devmajor
            0,  # devminor
            e.rdev[0],
            e.rdev[1],
            len(name),
            0,  # check
        )
        header = b"070701" + b"".join(f"{f:08X}".encode() for f in fields)
        out += header + name + _pad4(len(header) + len(name))
        out += e.data + _pad4(len(e.data))
    return bytes(out)


def entries(kernel: Kernel, busybox: Path = BUSYBOX, init: str = INIT_SCRIPT) -> list[Entry]:
    """The members of the guest initramfs."""
    if not busybox.is_file():
        raise VmError(f"{busybox} not found: install busybox-static")
    d, f, x = stat.S_IFDIR | 0o755, stat.S_IFREG | 0o644, stat.S_IFREG | 0o755
    items = [Entry(p, d) for p in ("bin", "dev", "etc", "lib", "lib/modules", "proc", "sys")]
    items += [Entry(p, d) for p in ("lower", "project", "rw", "newroot")]
    items.append(Entry("dev/console", stat.S_IFCHR | 0o600, rdev=(5, 1)))
    items.append(Entry("bin/busybox", x, busybox.read_bytes()))
    items += [Entry(f"bin/{a}", stat.S_IFLNK | 0o777, b"busybox") for a in APPLETS]
    for module in kernel.modules:
        items.append(Entry(f"lib/modules/{module.name}", f, module.read_bytes()))
    order = "".join(f"/lib/modules/{m.name}\n" for m in kernel.modules)
    items.append(Entry("etc/modules.load", f, order.encode()))
    items.append(Entry("init", x, init.encode()))
    return items


def image_key(kernel: Kernel, busybox: Path = BUSYBOX, init: str = INIT_SCRIPT) -> str:
    """Cache key of the archive: everything that goes into it."""
    parts = [FORMAT, kernel.version, init, file_digest(busybox)]
    parts += [f"{m.name}:{file_digest(m)}" for m in kernel.modules]
    return f"{kernel.version}-{digest(parts)}"


def build(kernel: Kernel, cache: Path, busybox: Path = BUSYBOX) -> Path:
    """The initramfs for ``kernel`` in ``cache``, built unless an identical one is there."""
    path = cache / f"initramfs-{image_key(kernel, busybox)}.cpio.gz"
    if path.is_file():
        return path
    archive = gzip.compress(cpio_newc(entries(kernel, busybox)), compresslevel=6, mtime=0)
    tmp = path.with_suffix(f".tmp{os.getpid()}")
    tmp.write_bytes(archive)
    tmp.replace(path)
    return path
