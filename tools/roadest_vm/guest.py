"""What runs inside the guest: PID 1 (busybox sh, POSIX only) and the per-run command script.

Two kinds of guest share one initramfs, chosen by ``roadest.mode=`` on the kernel command line:

* ``vcan`` (default): the host's own root, and PID 1 runs the command itself (below);
* ``systemd``: the root is the systemd guest's layers (tags ``hostroot`` and ``project``, see
  :mod:`roadest_vm.rootfs`) with the checkout shared read-only at its host path (tag
  ``repo``); PID 1 brings up the vcans, adds :data:`RUNNER_UNIT` and ``switch_root``s into
  systemd, which boots to ``multi-user.target`` and then runs the command from that unit.

In ``vcan`` mode PID 1 loads the modules, mounts the host's root read-only over 9p (tag
``hostroot``) with a tmpfs overlay on top (the host's /tmp included: CI may clone there), mounts
the writable 9p share (tag ``share``) at its host path, brings up ``vcan0`` and ``vcan1`` (MTU 72:
CAN FD capable), chroots and runs ``<share>/cmd.sh``. Its exit status is written to
``<share>/rc`` and passed to qemu's ``isa-debug-exit`` port before powering off.
"""

from __future__ import annotations

import shlex
from collections.abc import Mapping, Sequence

READY_MARKER = "ROADEST_VM_READY"
FAIL_MARKER = "ROADEST_VM_FAIL"
#: printed by PID 1 just before it hands over to systemd
SWITCH_MARKER = "ROADEST_VM_SWITCH_ROOT"
EXIT_MARKER = "ROADEST_VM_EXIT"
#: CAN interfaces created in the guest; MTU 72 makes them CAN FD capable
VCAN_INTERFACES = ("vcan0", "vcan1")
CANFD_MTU = 72

RUNNER_UNIT_NAME = "roadest-vm-run.service"
RUNNER_SCRIPT_PATH = "/etc/roadest-vm-run.sh"
#: the systemd guest's test unit: after the boot to multi-user.target, run cmd.sh, power off
RUNNER_UNIT = f"""[Unit]
Description=roadest-can VM: run the test command once the system is up
After=multi-user.target

[Service]
# simple, not oneshot: the boot is finished once this starts, so systemd-analyze can tell its time
Type=simple
ExecStart=/bin/sh {RUNNER_SCRIPT_PATH}
StandardInput=null
StandardOutput=tty
StandardError=tty
TTYPath=/dev/console
"""
#: the script the runner unit starts (Debian's dash). The ready line gives the monotonic time at
#: which multi-user.target was reached (systemd's own figure, in microseconds since boot).
RUNNER_SCRIPT = f"""#!/bin/sh
SHARE=
for arg in $(cat /proc/cmdline); do
	case $arg in roadest.share=*) SHARE=${{arg#roadest.share=}} ;; esac
done
read -r up _ < /proc/uptime
mu=$(systemctl show -P ActiveEnterTimestampMonotonic multi-user.target)
echo "{READY_MARKER} uptime=$up multi_user_us=$mu"
systemctl list-units --state=failed --no-legend --plain --no-pager
sh "$SHARE/cmd.sh" < /dev/null
rc=$?
echo $rc > "$SHARE/rc"
sync
read -r up _ < /proc/uptime
echo "{EXIT_MARKER} rc=$rc uptime=$up"
printf "\\\\$(printf %o $((rc & 255)))" | dd of=/dev/port bs=1 seek=244 count=1 2>/dev/null
systemctl poweroff --force --force
"""

INIT_SCRIPT = f"""#!/bin/sh
# PID 1 of the roadest-can test VM (written by tools/roadest_vm/guest.py).
export PATH=/bin
uptime() {{ read -r up _ < /proc/uptime; echo "$up"; }}
leave() {{
	echo "{EXIT_MARKER} rc=$1 uptime=$(uptime)"
	# isa-debug-exit at port 0xf4: qemu exits with (value << 1) | 1
	printf "\\\\$(printf %o $(($1 & 255)))" | dd of=/dev/port bs=1 seek=244 count=1 2>/dev/null
	poweroff -f
}}
fail() {{ echo "{FAIL_MARKER}: $*"; sync; leave 125; }}

mount -t proc proc /proc
mount -t sysfs sysfs /sys
mount -t devtmpfs dev /dev
SHARE=
MODE=vcan
REPO=
for arg in $(cat /proc/cmdline); do
	case $arg in
	roadest.share=*) SHARE=${{arg#roadest.share=}} ;;
	roadest.mode=*) MODE=${{arg#roadest.mode=}} ;;
	roadest.repo=*) REPO=${{arg#roadest.repo=}} ;;
	esac
done
[ -n "$SHARE" ] || fail "no roadest.share= on the kernel command line"

while read -r module; do
	insmod "$module" || fail "insmod $module"
done < /etc/modules.load

mount -t 9p -o trans=virtio,version=9p2000.L,ro,msize=512000,cache=loose hostroot /lower \\
	|| fail "9p mount of the host root"
LOWER=/lower
if [ "$MODE" = systemd ]; then
	mount -t 9p -o trans=virtio,version=9p2000.L,ro,msize=512000,cache=loose project /project \\
		|| fail "9p mount of the project layer"
	LOWER=/project:/lower
fi
mount -t tmpfs -o mode=0755 tmpfs /rw || fail "tmpfs for the overlay"
mkdir -p /rw/upper /rw/work
mount -t overlay overlay -o lowerdir=$LOWER,upperdir=/rw/upper,workdir=/rw/work /newroot \\
	|| fail "overlay root"
R=/newroot
if [ "$MODE" = systemd ]; then
	[ -n "$REPO" ] || fail "no roadest.repo= on the kernel command line"
	# the checkout first: the share may be inside it (vm-cache/runs/), and is then mounted over it
	mkdir -p "$R$REPO"
	mount -t 9p -o trans=virtio,version=9p2000.L,ro,msize=512000,cache=loose repo "$R$REPO" \\
		|| fail "9p mount of the checkout at $REPO"
	mkdir -p "$R$SHARE"
	mount -t 9p -o trans=virtio,version=9p2000.L,msize=512000 share "$R$SHARE" \\
		|| fail "9p mount of the share at $SHARE"
	for dev in {" ".join(VCAN_INTERFACES)}; do
		ip link add dev $dev type vcan && ip link set $dev mtu {CANFD_MTU} && ip link set $dev up \\
			|| fail "bringing up $dev"
	done
	cat > $R/etc/systemd/system/{RUNNER_UNIT_NAME} <<'ROADEST_EOF' || fail "writing the runner unit"
{RUNNER_UNIT}ROADEST_EOF
	cat > $R{RUNNER_SCRIPT_PATH} <<'ROADEST_EOF' || fail "writing the runner script"
{RUNNER_SCRIPT}ROADEST_EOF
	mkdir -p $R/etc/systemd/system/multi-user.target.wants
	ln -sf ../{RUNNER_UNIT_NAME} $R/etc/systemd/system/multi-user.target.wants/{RUNNER_UNIT_NAME}
	echo "{SWITCH_MARKER} uptime=$(uptime)"
	umount /proc /sys /dev
	exec switch_root $R /lib/systemd/systemd
fi
mount -t proc proc $R/proc && mount -t sysfs sysfs $R/sys && mount -t devtmpfs dev $R/dev \\
	|| fail "proc, sys, dev in the new root"
mkdir -p $R/dev/pts $R/dev/shm
mount -t devpts devpts $R/dev/pts && mount -t tmpfs tmpfs $R/dev/shm || fail "devpts, shm"
# /tmp stays the host's, seen through the overlay (writes land in the tmpfs upper layer): a
# checkout or venv under /tmp (CI clones there) must be visible in the guest.
mount -t tmpfs -o mode=0755 tmpfs $R/run || fail "run"
mkdir -p "$R$SHARE" && mount -t 9p -o trans=virtio,version=9p2000.L,msize=512000 share "$R$SHARE" \\
	|| fail "9p mount of the share at $SHARE"

for dev in {" ".join(VCAN_INTERFACES)}; do
	ip link add dev $dev type vcan && ip link set $dev mtu {CANFD_MTU} && ip link set $dev up \\
		|| fail "bringing up $dev"
done
echo "{READY_MARKER} uptime=$(uptime)"

chroot $R /bin/sh "$SHARE/cmd.sh" < /dev/null
rc=$?
echo $rc > "$R$SHARE/rc"
sync
umount "$R$SHARE"
leave $rc
"""


def command_script(argv: Sequence[str], env: Mapping[str, str], cwd: str) -> str:
    """``cmd.sh``: run ``argv`` in ``cwd`` with exactly the environment ``env``."""
    if not argv:
        raise ValueError("empty command")
    assignments = " ".join(shlex.quote(f"{k}={v}") for k, v in sorted(env.items()))
    command = " ".join(shlex.quote(a) for a in argv)
    return (
        "#!/bin/sh\n"
        f"cd {shlex.quote(cwd)} || exit 125\n"
        f"exec /usr/bin/env -i {assignments} {command} 2>&1\n"
    )
