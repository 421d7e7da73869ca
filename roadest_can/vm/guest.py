"""What runs inside the guest: PID 1 (busybox sh, POSIX only) and the per-run command script.

PID 1 loads the modules, mounts the host's root read-only over 9p (tag ``hostroot``) with a tmpfs
overlay on top (the host's /tmp included: CI may clone there), mounts the writable 9p share (tag
``share``) at its host path, brings up ``vcan0`` and ``vcan1`` (MTU 72: CAN FD capable), chroots
and runs ``<share>/cmd.sh``. Its exit status is written to ``<share>/rc`` and passed to qemu's
``isa-debug-exit`` port before powering off.
"""

from __future__ import annotations

import shlex
from collections.abc import Mapping, Sequence

READY_MARKER = "ROADEST_VM_READY"
FAIL_MARKER = "ROADEST_VM_FAIL"
EXIT_MARKER = "ROADEST_VM_EXIT"
#: CAN interfaces created in the guest; MTU 72 makes them CAN FD capable
VCAN_INTERFACES = ("vcan0", "vcan1")
CANFD_MTU = 72

INIT_SCRIPT = f"""#!/bin/sh
# PID 1 of the roadest-can test VM (written by roadest_can/vm/guest.py).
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
for arg in $(cat /proc/cmdline); do
	case $arg in roadest.share=*) SHARE=${{arg#roadest.share=}} ;; esac
done
[ -n "$SHARE" ] || fail "no roadest.share= on the kernel command line"

while read -r module; do
	insmod "$module" || fail "insmod $module"
done < /etc/modules.load

mount -t 9p -o trans=virtio,version=9p2000.L,ro,msize=512000,cache=loose hostroot /lower \\
	|| fail "9p mount of the host root"
mount -t tmpfs -o mode=0755 tmpfs /rw || fail "tmpfs for the overlay"
mkdir -p /rw/upper /rw/work
mount -t overlay overlay -o lowerdir=/lower,upperdir=/rw/upper,workdir=/rw/work /newroot \\
	|| fail "overlay root"
R=/newroot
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
