"""The qemu command line and the accelerator choice.

TCG emulation with ``-cpu max`` is the default: numpy's wheels use instructions that qemu's
default CPU model lacks ("Illegal instruction"). KVM is used when ``/dev/kvm`` answers and a probe
boot showed it usable (on a nested guest it may open fine and still crawl); ``ROADEST_VM_ACCEL``
(``kvm`` or ``tcg``) overrides the choice.
"""

from __future__ import annotations

import enum
import fcntl
import os
from dataclasses import dataclass, field
from pathlib import Path

from roadest_vm.errors import VmError

ACCEL_ENV = "ROADEST_VM_ACCEL"
QEMU = "qemu-system-x86_64"
_KVM_GET_API_VERSION = 0xAE00
_KVM_API_VERSION = 12
#: the guest's isa-debug-exit port, written by the init script
DEBUG_EXIT_PORT = 0xF4


class Accel(enum.Enum):
    KVM = "kvm"
    TCG = "tcg"


@dataclass(frozen=True)
class VmSpec:
    """Everything that goes into one qemu invocation."""

    kernel: Path
    initramfs: Path
    share: Path  #: writable directory, mounted in the guest at the same path
    accel: Accel = Accel.TCG
    memory_mib: int = 1024
    cpus: int = 2
    host_root: Path = Path("/")
    extra_append: tuple[str, ...] = field(default_factory=tuple)
    #: further read-only 9p shares as (mount tag, host directory)
    extra_shares: tuple[tuple[str, Path], ...] = field(default_factory=tuple)


def kvm_openable(device: str = "/dev/kvm") -> bool:
    """``/dev/kvm`` opens read-write and speaks the stable KVM API."""
    try:
        fd = os.open(device, os.O_RDWR | os.O_CLOEXEC)
    except OSError:
        return False
    try:
        return fcntl.ioctl(fd, _KVM_GET_API_VERSION) == _KVM_API_VERSION
    except OSError:
        return False
    finally:
        os.close(fd)


def accel_override(environ: dict[str, str] | None = None) -> Accel | None:
    """The accelerator forced by ``ROADEST_VM_ACCEL``, or None to choose automatically."""
    value = (os.environ if environ is None else environ).get(ACCEL_ENV, "").strip().lower()
    if not value:
        return None
    try:
        return Accel(value)
    except ValueError:
        raise VmError(f"{ACCEL_ENV}={value!r}: expected 'kvm' or 'tcg'") from None


def command_line(spec: VmSpec) -> list[str]:
    """The qemu argv for ``spec``: no devices but the serial console, two 9p shares, debug exit."""
    for path in (spec.share, spec.host_root, *(p for _, p in spec.extra_shares)):
        if any(c.isspace() or c in ",=" for c in str(path)):
            raise VmError(f"{path}: the VM cannot share a path with whitespace, ',' or '='")
    if spec.accel is Accel.KVM:
        accel = ["-accel", "kvm", "-cpu", "host"]
    else:
        accel = ["-accel", "tcg", "-cpu", "max"]
    append = ["console=ttyS0", "quiet", "panic=-1", f"roadest.share={spec.share}"]
    append += spec.extra_append
    extra: list[str] = []
    for tag, path in spec.extra_shares:
        fsdev = f"local,id={tag},path={path},security_model=none,readonly=on,multidevs=remap"
        extra += ["-fsdev", fsdev]
        extra += ["-device", f"virtio-9p-pci,fsdev={tag},mount_tag={tag}"]
    return [
        QEMU,
        *accel,
        "-m", str(spec.memory_mib),
        "-smp", str(spec.cpus),
        "-nodefaults", "-no-user-config", "-display", "none", "-nic", "none",
        "-serial", "stdio", "-no-reboot",
        "-device", f"isa-debug-exit,iobase={DEBUG_EXIT_PORT:#x},iosize=0x04",
        "-kernel", str(spec.kernel),
        "-initrd", str(spec.initramfs),
        "-append", " ".join(append),
        "-fsdev",
        f"local,id=hostroot,path={spec.host_root},security_model=none,readonly=on,multidevs=remap",
        "-device", "virtio-9p-pci,fsdev=hostroot,mount_tag=hostroot",
        "-fsdev", f"local,id=share,path={spec.share},security_model=none,multidevs=remap",
        "-device", "virtio-9p-pci,fsdev=share,mount_tag=share",
        *extra,
    ]  # fmt: skip


def guest_status(qemu_returncode: int) -> int | None:
    """The value the guest wrote to isa-debug-exit (qemu exits with ``(v << 1) | 1``), or None.

    The process status has 8 bits, so only values below 128 come through whole; the runner reads
    the full status from the share and uses this only as a cross-check.
    """
    if qemu_returncode > 0 and qemu_returncode & 1:
        return qemu_returncode >> 1
    return None
