"""The initramfs archive: a newc cpio that busybox reads back; its cache key."""

from __future__ import annotations

import stat
import subprocess
from pathlib import Path

from roadest_vm import initramfs
from roadest_vm.initramfs import Entry
from roadest_vm.kernel import Kernel

BUSYBOX = Path("/bin/busybox")


def test_busybox_cpio_reads_the_archive_back(tmp_path):
    entries = [
        Entry("bin", stat.S_IFDIR | 0o755),
        Entry("bin/tool", stat.S_IFREG | 0o755, b"#!/bin/sh\necho odd length\n"),
        Entry("bin/link", stat.S_IFLNK | 0o777, b"tool"),
        Entry("etc", stat.S_IFDIR | 0o755),
        Entry("etc/empty", stat.S_IFREG | 0o644),
        Entry("etc/abc", stat.S_IFREG | 0o644, b"abc"),
    ]
    archive = tmp_path / "a.cpio"
    archive.write_bytes(initramfs.cpio_newc(entries))
    listing = subprocess.run(
        [str(BUSYBOX), "cpio", "-t", "-F", str(archive)], capture_output=True, text=True, check=True
    )
    assert listing.stdout.split() == [e.path for e in entries]
    out = tmp_path / "out"
    out.mkdir()
    subprocess.run(
        [str(BUSYBOX), "cpio", "-i", "-d", "-F", str(archive)], cwd=out, check=True,
        capture_output=True,
    )  # fmt: skip
    assert (out / "bin/tool").read_bytes() == entries[1].data
    assert (out / "bin/tool").stat().st_mode & 0o777 == 0o755
    assert (out / "bin/link").readlink() == Path("tool")
    assert (out / "etc/abc").read_bytes() == b"abc" and (out / "etc/empty").read_bytes() == b""


def test_archive_is_deterministic_and_four_byte_aligned():
    entries = [Entry("x", stat.S_IFREG | 0o644, b"12345")]
    first, second = initramfs.cpio_newc(entries), initramfs.cpio_newc(entries)
    assert first == second and len(first) % 4 == 0
    assert first.startswith(b"070701") and b"TRAILER!!!\0" in first


def _kernel(tmp_path: Path, module_bytes: bytes) -> Kernel:
    module = tmp_path / "vcan.ko"
    module.write_bytes(module_bytes)
    return Kernel("6.1.0-1-amd64", tmp_path / "vmlinuz", (module,))


def test_cache_key_follows_kernel_modules_and_init(tmp_path):
    k = _kernel(tmp_path, b"module v1")
    key = initramfs.image_key(k, BUSYBOX)
    assert key.startswith("6.1.0-1-amd64-")
    assert initramfs.image_key(k, BUSYBOX) == key
    assert initramfs.image_key(k, BUSYBOX, init="#!/bin/sh\n") != key
    assert initramfs.image_key(_kernel(tmp_path, b"module v2"), BUSYBOX) != key


def test_entries_hold_init_busybox_applets_and_the_module_order(tmp_path):
    members = {e.path: e for e in initramfs.entries(_kernel(tmp_path, b"m"), BUSYBOX)}
    assert stat.S_IMODE(members["init"].mode) == 0o755
    assert members["etc/modules.load"].data == b"/lib/modules/vcan.ko\n"
    assert members["bin/insmod"].data == b"busybox"
    assert members["dev/console"].rdev == (5, 1)
