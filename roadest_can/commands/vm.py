"""``roadest-can vm``: the project's qemu VM with a real SocketCAN stack (vcan0, vcan1).

``roadest-can vm build`` downloads the Debian kernel and builds the initramfs into the cache (the
test harness does the same on demand); ``roadest-can vm run -- CMD...`` boots the VM, runs CMD in
the current directory of the host's own tree (shared read-only, writes vanish) and exits with its
status, e.g. ``roadest-can vm run -- candump -n 1 vcan0`` or
``roadest-can vm run -- python -m pytest -m vcan``.
``ROADEST_VM_ACCEL=kvm|tcg`` forces the accelerator, ``ROADEST_VM_CACHE`` the cache.
"""

from __future__ import annotations

import argparse
import sys

from roadest_can.argtypes import duration_s
from roadest_can.errors import VmError
from roadest_can.vm.qemu import Accel
from roadest_can.vm.runner import DEFAULT_TIMEOUT_S, build_image, choose_accel, run_in_vm


def add_subparser(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser(
        "vm", help="build or run the qemu VM with SocketCAN (vcan0)", description=__doc__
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
    run.add_argument("command", nargs=argparse.REMAINDER, help="-- CMD [ARG...]")
    run.set_defaults(func=run_command)


def run_build(args: argparse.Namespace) -> int:
    image = build_image()
    print(f"kernel    {image.kernel.version}: {image.kernel.vmlinuz}")
    print(f"initramfs {image.initramfs}")
    print(f"accel     {choose_accel(image).value}")
    return 0


def run_command(args: argparse.Namespace) -> int:
    command = args.command[1:] if args.command[:1] == ["--"] else args.command
    if not command:
        raise VmError("no command given: roadest-can vm run -- CMD [ARG...]")
    image = build_image()
    accel = Accel(args.accel) if args.accel else choose_accel(image)
    result = run_in_vm(command, timeout_s=args.timeout, image=image, accel=accel, echo=_print_line)
    print(
        f"roadest-can vm: {accel.value}, vcan up after {result.boot_to_ready_s or 0:.1f} s, "
        f"run {result.wall_s:.1f} s, exit {result.returncode}; log {result.serial_log}",
        file=sys.stderr,
    )
    return result.returncode


def _print_line(line: str) -> None:
    print(line, flush=True)
