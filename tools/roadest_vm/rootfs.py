"""The systemd guest's root file system: Debian with systemd as PID 1, and the project's wheel.

Two cached layers, each in its own directory under the VM cache, shared into the guest over 9p and
stacked there with overlayfs (writes land in a tmpfs and vanish at power-off):

* the **system** (``systemd-rootfs-<key>/``): the Debian bookworm ``minbase`` tarball that the
  container test makes as well (:func:`base_tarball`, made once with ``debootstrap`` and shared),
  plus :data:`PACKAGES` installed with apt in a chroot, and a minimal unit set (:data:`MASKED`:
  no getty, no logind, no timers) so that the boot to ``multi-user.target`` stays short. Keyed on
  everything that goes into it; rebuilt only when that changes.
* the **project** (``systemd-project-<wheel digest>/``): ``/opt/roadest-can``, a venv made by the
  guest's own Python into which the wheel built from this checkout is installed with its runtime
  dependencies (downloaded once into ``wheelhouse/``, then installed with ``--no-index``): the
  guest runs the product as a vehicle would, from its wheel, and so proves the wheel.

Building needs root (``debootstrap``, ``chroot``, bind mounts) and apt access to a Debian mirror.
"""

from __future__ import annotations

import contextlib
import hashlib
import logging
import os
import shutil
import subprocess
import sys
import tempfile
from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path

from roadest_vm.cache import digest, file_digest
from roadest_vm.errors import VmError

log = logging.getLogger(__name__)

MIRROR_ENV = "DEBIAN_MIRROR"
DEFAULT_MIRROR = "http://deb.debian.org/debian"
SUITE = "bookworm"
BASE_TARBALL_NAME = f"debian-{SUITE}-minbase.tar"
#: what the slim base leaves out (docs, man pages, locales, apt caches)
SLIM_EXCLUDES = (
    "./var/cache/apt/archives/*.deb",
    "./var/cache/apt/*.bin",
    "./var/lib/apt/lists/*",
    "./usr/share/doc/*",
    "./usr/share/man/*",
    "./usr/share/locale/*",
)
#: Debian packages of the systemd guest: systemd as PID 1 (udev for the network device units
#: that the link unit binds to), ip, can-utils as the bus peers, Python for the wheel's venv and
#: pytest for the tests that run inside
PACKAGES = (
    "systemd",
    "systemd-sysv",
    "udev",
    "iproute2",
    "can-utils",
    "python3",
    "python3-venv",
    "python3-pytest",
)
#: units that a test guest does not need and that would lengthen its boot or wait for input
MASKED = (
    "getty.target",
    "getty@.service",
    "serial-getty@.service",
    "console-getty.service",
    "systemd-logind.service",  # wants D-Bus, which the guest does not run
    "systemd-firstboot.service",
    "systemd-timesyncd.service",
    "apt-daily.timer",
    "apt-daily-upgrade.timer",
    "dpkg-db-backup.timer",
    "e2scrub_all.timer",
    "e2scrub_reap.service",
    "fstrim.timer",
    "systemd-tmpfiles-clean.timer",
    "ldconfig.service",
    "systemd-hwdb-update.service",
    "systemd-journal-catalog-update.service",
    "systemd-update-done.service",
    "systemd-update-utmp.service",
    "systemd-update-utmp-runlevel.service",
    "systemd-user-sessions.service",  # nobody logs in
    "systemd-sysusers.service",  # the users were made when the packages were installed
    "systemd-modules-load.service",  # the initramfs loads the modules
    "systemd-sysctl.service",
    "systemd-random-seed.service",
    "systemd-journal-flush.service",  # the journal is volatile (RAM only)
    "systemd-remount-fs.service",
    "systemd-pstore.service",
    "dev-hugepages.mount",
    "sys-kernel-debug.mount",
    "sys-kernel-tracing.mount",
    "sys-kernel-config.mount",
    "sys-fs-fuse-connections.mount",
    "proc-sys-fs-binfmt_misc.automount",
)
#: where the project's venv lives in the guest (and the wheels are mounted while building it)
VENV = "/opt/roadest-can"
WHEELS_MOUNT = "/mnt/wheels"
#: bumped when the layout of a layer changes, so cached layers are rebuilt
FORMAT = "2"


@dataclass(frozen=True)
class SystemdRoot:
    """The two layers of the systemd guest's root (lowest first)."""

    system: Path  #: the Debian root with systemd
    project: Path  #: holds ``opt/roadest-can``, the venv with the project's wheel
    wheel: Path  #: the wheel installed in the project layer


def _run(cmd: Sequence[str], timeout_s: float = 900, **kwargs: object) -> str:
    try:
        done = subprocess.run(
            list(cmd), capture_output=True, text=True, timeout=timeout_s, check=False, **kwargs
        )  # type: ignore[call-overload]
    except (OSError, subprocess.TimeoutExpired) as exc:
        raise VmError(f"{' '.join(cmd)}: {exc}") from exc
    if done.returncode != 0:
        raise VmError(
            f"{' '.join(cmd)} exited {done.returncode}:\n{done.stdout[-2000:]}\n"
            f"{done.stderr[-2000:]}"
        )
    return str(done.stdout)


def _need_root(what: str) -> None:
    if os.geteuid() != 0:
        raise VmError(f"{what} needs root (debootstrap, chroot and mount): run it with sudo")


def base_tarball(directory: Path, mirror: str | None = None) -> Path:
    """A Debian bookworm ``minbase`` root as a tar in ``directory``, made once by debootstrap."""
    tarball = directory / BASE_TARBALL_NAME
    if tarball.is_file():
        return tarball
    _need_root("debootstrap")
    if shutil.which("debootstrap") is None:
        raise VmError("debootstrap not found: apt-get install debootstrap")
    directory.mkdir(parents=True, exist_ok=True)
    mirror = mirror or os.environ.get(MIRROR_ENV, DEFAULT_MIRROR)
    with tempfile.TemporaryDirectory(dir=directory, prefix=".debootstrap-") as tmp:
        rootfs = Path(tmp) / "rootfs"
        log.info("debootstrap %s into %s", SUITE, rootfs)
        _run(["debootstrap", "--variant=minbase", SUITE, str(rootfs), mirror])
        partial = tarball.with_suffix(f".partial{os.getpid()}")
        excludes = [f"--exclude={pattern}" for pattern in SLIM_EXCLUDES]
        _run(["tar", "-C", str(rootfs), *excludes, "-cf", str(partial), "."])
        partial.replace(tarball)
    return tarball


def system_key(tarball: Path) -> str:
    """Cache key of the system layer: the base, the packages, the unit set, this layout."""
    return digest([FORMAT, file_digest(tarball), *PACKAGES, "--", *MASKED])


@contextlib.contextmanager
def _mounted(source: str, target: Path, *options: str) -> Iterator[None]:
    target.mkdir(parents=True, exist_ok=True)
    _run(["mount", *options, source, str(target)])
    try:
        yield
    finally:
        subprocess.run(["umount", "-l", str(target)], check=False, capture_output=True)


def build_system(cache: Path) -> Path:
    """The system layer in ``cache``, built from the base tarball unless the same one is there."""
    tarball = base_tarball(cache / "container")
    dest = cache / f"systemd-rootfs-{system_key(tarball)}"
    if (dest / ".complete").is_file():
        return dest
    _need_root("building the systemd guest")
    shutil.rmtree(dest, ignore_errors=True)
    with tempfile.TemporaryDirectory(dir=cache, prefix=".systemd-rootfs-") as tmp:
        root = Path(tmp) / "root"
        root.mkdir()
        log.info("building the systemd guest's root in %s", root)
        _run(["tar", "-C", str(root), "-xf", str(tarball)])
        shutil.copyfile("/etc/resolv.conf", root / "etc/resolv.conf")  # apt in the chroot
        env = {"PATH": "/usr/sbin:/usr/bin:/sbin:/bin", "DEBIAN_FRONTEND": "noninteractive"}
        with _mounted("proc", root / "proc", "-t", "proc"):
            _run(["chroot", str(root), "apt-get", "update", "-qq"], env=env)
            install = ["apt-get", "install", "-y", "-qq", "--no-install-recommends", *PACKAGES]
            _run(["chroot", str(root), *install], env=env)
            _run(["chroot", str(root), "apt-get", "clean"], env=env)
        _configure(root, system_key(tarball))
        staging = Path(tmp) / "layer"
        staging.mkdir()
        root.rename(staging / "root")
        (staging / ".complete").write_text(system_key(tarball) + "\n")
        staging.rename(dest)
    return dest


def _configure(root: Path, key: str) -> None:
    """A quiet, fast-booting test system: no login prompts, fixed identity, volatile journal."""
    shutil.rmtree(root / "var/lib/apt/lists", ignore_errors=True)
    (root / "var/lib/apt/lists").mkdir()
    units = root / "etc/systemd/system"
    units.mkdir(parents=True, exist_ok=True)
    for unit in MASKED:
        link = units / unit
        link.unlink(missing_ok=True)
        link.symlink_to("/dev/null")
    default = units / "default.target"
    default.unlink(missing_ok=True)
    default.symlink_to("/lib/systemd/system/multi-user.target")
    # A fixed machine id: not a first boot (systemd-firstboot would prompt), the same every run.
    (root / "etc/machine-id").write_text(hashlib.sha256(key.encode()).hexdigest()[:32] + "\n")
    (root / "etc/hostname").write_text("roadest-vm\n")
    (root / "etc/fstab").write_text("# the root is an overlay set up by the initramfs\n")
    (root / "etc/resolv.conf").write_text("")  # the guest has no network
    journald = root / "etc/systemd/journald.conf.d"
    journald.mkdir(parents=True, exist_ok=True)
    (journald / "roadest-vm.conf").write_text("[Journal]\nStorage=volatile\n")  # RAM only
    for mountpoint in (VENV, WHEELS_MOUNT):
        (root / mountpoint.lstrip("/")).mkdir(parents=True, exist_ok=True)


def build_wheel(dest: Path, source: Path, python: str = sys.executable) -> Path:
    """The project's wheel built from the checkout ``source`` into ``dest`` (pure Python)."""
    dest.mkdir(parents=True, exist_ok=True)
    for old in dest.glob("roadest_can-*.whl"):
        old.unlink()
    # SOURCE_DATE_EPOCH: the same sources give the same wheel (and so the same cached layer).
    env = dict(os.environ, ROADEST_CAN_COMPILE="0", SOURCE_DATE_EPOCH="315532800")
    _run(
        [python, "-m", "pip", "wheel", "--no-deps", "--no-build-isolation", "-q", "-w", str(dest),
         str(source)],
        env=env,
    )  # fmt: skip
    wheels = sorted(dest.glob("roadest_can-*.whl"))
    if len(wheels) != 1:
        raise VmError(f"pip wheel left {len(wheels)} roadest_can wheels in {dest}")
    return wheels[0]


def wheelhouse(cache: Path, wheel: Path, python: str = sys.executable) -> Path:
    """``cache/wheelhouse`` holding the wheel's runtime dependencies (downloaded when missing)."""
    house = cache / "wheelhouse"
    house.mkdir(parents=True, exist_ok=True)
    # pip download is a no-op for the wheels already there (it resolves against --find-links).
    _run(
        [python, "-m", "pip", "download", "-q", "--only-binary=:all:", "--find-links", str(house),
         "--dest", str(house), str(wheel)],
        timeout_s=600,
    )  # fmt: skip
    return house


def install_venv(root: Path, wheel: Path, house: Path, venv: Path) -> None:
    """Make the venv ``venv`` (mounted at :data:`VENV` in ``root``) and install ``wheel`` in it."""
    env = {"PATH": "/usr/sbin:/usr/bin:/sbin:/bin", "PIP_DISABLE_PIP_VERSION_CHECK": "1"}
    inside = f"{WHEELS_MOUNT}/{wheel.name}"
    with (
        _mounted(str(venv), root / VENV.lstrip("/"), "--bind"),
        _mounted(str(house), root / WHEELS_MOUNT.lstrip("/"), "--bind"),
    ):
        shutil.copy2(wheel, house / wheel.name)
        try:
            _run(["chroot", str(root), "/usr/bin/python3", "-m", "venv", VENV], env=env)
            pip = [f"{VENV}/bin/pip", "install", "-q", "--no-index", "--no-compile"]
            _run(["chroot", str(root), *pip, "--find-links", WHEELS_MOUNT, inside], env=env)
            # Byte-compile now: in the guest the layer is read-only and Python 13-50x slower.
            _run(["chroot", str(root), f"{VENV}/bin/python", "-m", "compileall", "-q", VENV],
                 env=env)  # fmt: skip
        finally:
            (house / wheel.name).unlink(missing_ok=True)


def build_project(cache: Path, system: Path, source: Path) -> tuple[Path, Path]:
    """The project layer for the checkout ``source``: (layer directory, wheel)."""
    wheel = build_wheel(cache / "wheels", source)
    dest = cache / f"systemd-project-{digest([FORMAT, file_digest(wheel), system.name])}"
    if (dest / ".complete").is_file():
        return dest, wheel
    _need_root("building the systemd guest")
    house = wheelhouse(cache, wheel)
    shutil.rmtree(dest, ignore_errors=True)
    with tempfile.TemporaryDirectory(dir=cache, prefix=".systemd-project-") as tmp:
        staging = Path(tmp) / "layer"
        venv = staging / "root" / VENV.lstrip("/")
        venv.mkdir(parents=True)
        log.info("installing %s into the guest's %s", wheel.name, VENV)
        install_venv(system / "root", wheel, house, venv)
        (staging / ".complete").write_text(wheel.name + "\n")
        staging.rename(dest)
    for old in cache.glob("systemd-project-*"):  # one wheel's layer is enough to keep
        if old != dest:
            shutil.rmtree(old, ignore_errors=True)
    return dest, wheel


def prepare(cache: Path, source: Path) -> SystemdRoot:
    """Both layers for the checkout ``source``, built unless cached."""
    system = build_system(cache)
    project, wheel = build_project(cache, system, source)
    return SystemdRoot(system / "root", project / "root", wheel)
