"""``.venv/bin/python tools/roadest-vm`` (the venv's Python: it builds the wheel): the VM.

``roadest-vm build`` downloads the Debian kernel and builds the initramfs into the cache (the test
harness does the same on demand); ``roadest-vm run -- CMD...`` boots the VM, runs CMD in
the current directory on the host's own tree with vcan0 and vcan1 up, and exits with CMD's
status, e.g. ``.venv/bin/python tools/roadest-vm run -- candump -n 1 vcan0`` or
``... run -- .venv/bin/python -m pytest -m vcan``. ``--systemd`` boots the
systemd guest instead (the project from its wheel, systemd as PID 1; run from the checkout).
``ROADEST_VM_ACCEL=kvm|tcg`` forces the accelerator, ``ROADEST_VM_CACHE`` the cache.
"""

from __future__ import annotations

import argparse
import logging
import sys
from pathlib import Path

from roadest_can.argtypes import duration_s
from roadest_vm import rootfs
from roadest_vm.errors import VmError
from roadest_vm.qemu import Accel
from roadest_vm.runner import DEFAULT_TIMEOUT_S, build_image, choose_accel, run_in_vm


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="roadest-vm", description="build or run the qemu VM with SocketCAN (vcan0)"
    )
    actions = parser.add_subparsers(dest="vm_action", metavar="ACTION", required=True)
    build = actions.add_parser("build", help="prepare kernel and initramfs in the cache")
    build.set_defaults(func=run_build)
    run = actions.add_parser("run", help="boot the VM and run a command in it")
    run.add_argument(
        "--accel", choices=[a.value for a in Accel], help="default: KVM if usable, else TCG"
    )
    run.add_argument(
        "--timeout",
        type=duration_s,
        default=DEFAULT_TIMEOUT_S,
        metavar="SECONDS",
        help=f"kill the VM after this long (default {DEFAULT_TIMEOUT_S:g})",
    )
    run.add_argument("--systemd", action="store_true", help="boot the systemd guest (root)")
    run.add_argument("command", nargs=argparse.REMAINDER, help="-- CMD [ARG...]")
    run.set_defaults(func=run_command)
    return parser


def run_build(args: argparse.Namespace) -> int:
    image = build_image()
    print(f"kernel    {image.kernel.version}: {image.kernel.vmlinuz}")
    print(f"initramfs {image.initramfs}")
    print(f"accel     {choose_accel(image).value}")
    return 0


def run_command(args: argparse.Namespace) -> int:
    command = args.command[1:] if args.command[:1] == ["--"] else args.command
    if not command:
        raise VmError("no command given: roadest-vm run -- CMD [ARG...]")
    image = build_image()
    accel = Accel(args.accel) if args.accel else choose_accel(image)
    systemd = rootfs.prepare(image.cache, Path.cwd()) if args.systemd else None
    result = run_in_vm(
        command, timeout_s=args.timeout, image=image, accel=accel, echo=_print_line,
        systemd=systemd,
    )  # fmt: skip
    print(
        f"roadest-vm: {accel.value}, ready after {result.boot_to_ready_s or 0:.1f} s, "
        f"run {result.wall_s:.1f} s, exit {result.returncode}; log {result.serial_log}",
        file=sys.stderr,
    )
    return result.returncode


def _print_line(line: str) -> None:
    print(line, flush=True)


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    logging.basicConfig(level=logging.INFO, format="%(levelname)s %(name)s: %(message)s")
    try:
        return int(args.func(args))
    except VmError as exc:
        print(f"roadest-vm: error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
