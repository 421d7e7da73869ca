"""Kernel package resolution and module dependency order (no download, no boot)."""

from __future__ import annotations

import struct
from pathlib import Path

import pytest

from roadest_vm import kernel
from roadest_vm.errors import VmError

APT_DEPENDS = """linux-image-amd64
  Depends: linux-image-6.1.0-58-amd64
"""


def test_the_metapackage_dependency_names_the_kernel():
    package = kernel.parse_apt_depends(APT_DEPENDS)
    assert package == "linux-image-6.1.0-58-amd64"
    assert kernel.kernel_version(package) == "6.1.0-58-amd64"


def test_no_kernel_dependency_is_an_error():
    with pytest.raises(VmError, match="no linux-image"):
        kernel.parse_apt_depends("linux-image-amd64\n  Depends: <virtual>\n")
    with pytest.raises(VmError):
        kernel.kernel_version("linux-headers-6.1")


def test_module_names_use_underscores():
    assert kernel.module_name("kernel/net/can/can-raw.ko") == "can_raw"
    assert kernel.module_name(Path("x/9pnet_virtio.ko.xz")) == "9pnet_virtio"


GRAPH = {"vcan": ["can_dev"], "can_dev": [], "can_raw": ["can"], "can": [], "9p": ["netfs"]}


def _available(names):
    return {n: Path(f"/m/{n}.ko") for n in names}


def _depends(path: Path) -> list[str]:
    return GRAPH[path.stem]


def test_load_order_puts_dependencies_first_and_skips_builtins():
    order = kernel.load_order(
        ["can_raw", "vcan", "can", "9p"], _available(GRAPH), ["netfs"], _depends
    )
    names = [p.stem for p in order]
    assert names == ["can", "can_raw", "can_dev", "vcan", "9p"]


def test_missing_module_and_cycle_are_errors():
    with pytest.raises(VmError, match="'can_dev'.*not found"):
        kernel.load_order(["vcan"], _available(["vcan"]), [], _depends)
    cyclic = {"a": ["b"], "b": ["a"]}
    with pytest.raises(VmError, match="cycle: a -> b -> a"):
        kernel.load_order(["a"], _available(cyclic), [], lambda p: cyclic[p.stem])


def elf_with_modinfo(modinfo: bytes) -> bytes:
    """A minimal ELF64 relocatable with sections: null, .modinfo, .shstrtab."""
    shstrtab = b"\0.modinfo\0.shstrtab\0"
    body_off = 64
    modinfo_off, shstr_off = body_off, body_off + len(modinfo)
    shoff = shstr_off + len(shstrtab)
    header = b"\x7fELF" + bytes([2, 1, 1]) + bytes(9)
    header += struct.pack("<HHIQQQIHHHHHH", 1, 62, 1, 0, 0, shoff, 0, 64, 0, 0, 64, 3, 2)

    def sh(name: int, offset: int, size: int) -> bytes:
        return struct.pack("<IIQQQQIIQQ", name, 1, 0, 0, offset, size, 0, 0, 1, 0)

    sections = bytes(64) + sh(1, modinfo_off, len(modinfo)) + sh(10, shstr_off, len(shstrtab))
    return header + modinfo + shstrtab + sections


def test_modinfo_section_is_read_from_the_elf(tmp_path):
    module = tmp_path / "9p.ko"
    module.write_bytes(elf_with_modinfo(b"license=GPL\0depends=9pnet,fscache,netfs\0name=9p\0"))
    assert kernel.read_modinfo(module.read_bytes())["name"] == "9p"
    assert kernel.module_dependencies(module) == ["9pnet", "fscache", "netfs"]


def test_a_module_without_dependencies_and_a_non_elf():
    assert kernel.read_modinfo(elf_with_modinfo(b"depends=\0name=can\0"))["depends"] == ""
    with pytest.raises(VmError, match="ELF64"):
        kernel.read_modinfo(b"#!/bin/sh\n")
