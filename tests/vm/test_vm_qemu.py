"""The qemu command line and accelerator choice (nothing is booted)."""

from __future__ import annotations

from pathlib import Path

import pytest

from roadest_vm import qemu
from roadest_vm.errors import VmError
from roadest_vm.qemu import Accel, VmSpec

SPEC = VmSpec(Path("/c/vmlinuz"), Path("/c/initramfs.cpio.gz"), Path("/c/runs/1"))


def _option(argv: list[str], flag: str) -> list[str]:
    return [argv[i + 1] for i, a in enumerate(argv) if a == flag]


def test_default_is_tcg_with_cpu_max_and_no_devices_but_ours():
    argv = qemu.command_line(SPEC)
    assert _option(argv, "-accel") == ["tcg"] and _option(argv, "-cpu") == ["max"]
    assert {"-nodefaults", "-no-reboot"} <= set(argv)
    assert _option(argv, "-nic") == ["none"] and _option(argv, "-m") == ["1024"]
    assert _option(argv, "-device")[0] == "isa-debug-exit,iobase=0xf4,iosize=0x04"
    assert "roadest.share=/c/runs/1" in _option(argv, "-append")[0].split()
    hostroot, share = _option(argv, "-fsdev")
    assert "path=/," in hostroot and "readonly=on" in hostroot
    assert "path=/c/runs/1," in share and "readonly" not in share


def test_kvm_uses_the_host_cpu():
    argv = qemu.command_line(VmSpec(SPEC.kernel, SPEC.initramfs, SPEC.share, Accel.KVM))
    assert _option(argv, "-accel") == ["kvm"] and _option(argv, "-cpu") == ["host"]


@pytest.mark.parametrize("share", ["/c/my runs", "/c/a,b", "/c/a=b"])
def test_paths_qemu_or_the_kernel_command_line_would_split_are_refused(share):
    with pytest.raises(VmError, match="cannot share"):
        qemu.command_line(VmSpec(SPEC.kernel, SPEC.initramfs, Path(share)))


def test_debug_exit_status_decoding():
    assert qemu.guest_status(1) == 0
    assert qemu.guest_status((3 << 1) | 1) == 3
    assert qemu.guest_status(0) is None  # powered off without writing the port
    assert qemu.guest_status(-6) is None  # qemu itself aborted


def test_accel_override_from_the_environment():
    assert qemu.accel_override({}) is None
    assert qemu.accel_override({qemu.ACCEL_ENV: "KVM"}) is Accel.KVM
    assert qemu.accel_override({qemu.ACCEL_ENV: "tcg"}) is Accel.TCG
    with pytest.raises(VmError, match="expected 'kvm' or 'tcg'"):
        qemu.accel_override({qemu.ACCEL_ENV: "hvf"})


def test_a_missing_kvm_device_is_not_openable(tmp_path):
    assert not qemu.kvm_openable(str(tmp_path / "kvm"))
