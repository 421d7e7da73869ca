"""Prepare the VM image and run one command in the guest: :func:`run_in_vm`.

The command runs in the host's own tree (the host root is shared read-only, writes land in a tmpfs
overlay and vanish), so the repository's venv and can-utils are usable inside as they are. Output
comes back on the serial console (kept in ``<run>/serial.log``), the exit status through the
writable share ``<run>/``, which the command can also use for result files.
"""

from __future__ import annotations

import dataclasses
import logging
import os
import platform
import shutil
import subprocess
import threading
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

from roadest_vm import cache as vm_cache
from roadest_vm import guest, initramfs, kernel, qemu, rootfs
from roadest_vm.errors import VmError
from roadest_vm.qemu import Accel

log = logging.getLogger(__name__)

IN_VM_ENV = "ROADEST_IN_VM"
DEFAULT_TIMEOUT_S = 600.0
#: a KVM probe boot slower than this to vcan-up means KVM is there but unusable (nested guest);
#: TCG reaches it in 2.5-4 s on our machines, a working KVM well under a second
KVM_READY_LIMIT_S = 8.0
KEEP_RUNS = 8
#: host environment variables handed to the guest command (plus any ``ROADEST_*``)
PASSED_ENV = (
    "CI", "HOME", "LANG", "LC_ALL", "LC_CTYPE", "PATH", "PYTHONHASHSEED", "PYTHONPATH",
    "PYTHONDONTWRITEBYTECODE", "PYTHONWARNINGS", "TZ", "USER", "VIRTUAL_ENV",
)  # fmt: skip
TAIL_LINES = 40


@dataclass(frozen=True)
class VmImage:
    """A bootable guest: kernel and initramfs in the cache."""

    kernel: kernel.Kernel
    initramfs: Path
    cache: Path


@dataclass(frozen=True)
class VmRun:
    """The outcome of one command run in the guest."""

    returncode: int
    share: Path  #: the run's directory, shared read-write with the guest
    serial_log: Path
    accel: Accel
    boot_to_ready_s: float | None  #: host wall time from qemu start to vcan up (systemd: the run)
    guest_ready_uptime_s: float | None  #: the guest's own uptime then
    wall_s: float  #: host wall time of the whole VM run
    #: systemd guest: monotonic time since boot at which multi-user.target was reached, s
    multi_user_s: float | None = None

    def output(self) -> str:
        return self.serial_log.read_text(errors="replace")


#: niceness of the emulator when the harness may raise priority (root): a busy host (a test
#: worker, a build, another user's job) then takes its CPU from its own processes and not from
#: the guest, whose HIL tests play 100 Hz traffic in real time (a starved TCG guest stalls for
#: hundreds of ms, and the tests' books, which count what a stall skips, stay right, but the
#: ECU skips frames and the run says less)
QEMU_NICENESS = -10


def prioritised(argv: list[str]) -> list[str]:
    """``argv`` under ``nice -n QEMU_NICENESS`` where that is allowed (root), else as it is."""
    if os.geteuid() != 0 or shutil.which("nice") is None:
        return argv
    return ["nice", "-n", str(QEMU_NICENESS), *argv]


def build_image(cache: Path | None = None) -> VmImage:
    """Download and unpack the kernel and build the initramfs, unless they are cached."""
    directory = cache or vm_cache.cache_dir()
    with vm_cache.locked(directory):
        k = kernel.prepare(directory)
        return VmImage(k, initramfs.build(k, directory), directory)


def guest_env(extra: Mapping[str, str] | None = None) -> dict[str, str]:
    """The environment of the guest command: selected host variables, ``ROADEST_IN_VM=1``."""
    env = {k: v for k, v in os.environ.items() if k in PASSED_ENV or k.startswith("ROADEST_")}
    path = env.get("PATH", "/usr/bin:/bin").split(":")
    env["PATH"] = ":".join(path + [p for p in ("/usr/sbin", "/sbin") if p not in path])
    env.pop(vm_cache.ENV_VAR, None)
    env.update(extra or {})
    env[IN_VM_ENV] = "1"
    return env


#: the systemd guest's command environment: the project's venv first, as on a vehicle
SYSTEMD_GUEST_PATH = f"{rootfs.VENV}/bin:/usr/local/bin:/usr/sbin:/usr/bin:/sbin:/bin"
GUEST_KIND_ENV = "ROADEST_GUEST"


def systemd_guest_env(extra: Mapping[str, str] | None = None) -> dict[str, str]:
    """The environment of a command in the systemd guest (none of the host's paths)."""
    env = {"PATH": SYSTEMD_GUEST_PATH, "HOME": "/root", "LANG": "C.UTF-8"}
    env |= {k: v for k, v in os.environ.items() if k in ("CI", "PYTHONHASHSEED", "TZ")}
    env |= {"PYTHONDONTWRITEBYTECODE": "1", IN_VM_ENV: "1", GUEST_KIND_ENV: "systemd"}
    env.update(extra or {})
    return env


def tail(text: str, lines: int = TAIL_LINES) -> str:
    return "\n".join(text.splitlines()[-lines:])


def choose_accel(image: VmImage) -> Accel:
    """``ROADEST_VM_ACCEL`` if set; KVM if it works and a (cached) probe boot was fast; else TCG."""
    forced = qemu.accel_override()
    if forced is not None:
        return forced
    if not qemu.kvm_openable():
        return Accel.TCG
    verdict = image.cache / f"kvm-probe-{platform.release()}-{image.kernel.version}.txt"
    if not verdict.is_file():
        verdict.write_text(_probe_kvm(image).value + "\n")
    return Accel(verdict.read_text().strip())


def _probe_kvm(image: VmImage) -> Accel:
    try:
        run = run_in_vm(["true"], image=image, accel=Accel.KVM, timeout_s=4 * KVM_READY_LIMIT_S)
    except VmError as exc:
        log.info("KVM probe boot failed, using TCG: %s", exc)
        return Accel.TCG
    ready = run.boot_to_ready_s
    if run.returncode != 0 or ready is None or ready > KVM_READY_LIMIT_S:
        log.info("KVM probe: vcan up after %s s, using TCG", ready)
        return Accel.TCG
    return Accel.KVM


def new_share(cache: Path) -> Path:
    """A fresh run directory under ``<cache>/runs``; older runs beyond the last few are removed."""
    runs = cache / "runs"
    runs.mkdir(parents=True, exist_ok=True)
    for old in sorted(runs.iterdir())[:-KEEP_RUNS]:
        shutil.rmtree(old, ignore_errors=True)
    share = runs / f"{time.strftime('%Y%m%d-%H%M%S')}-{os.getpid()}-{time.monotonic_ns() % 10**6}"
    share.mkdir()
    return share


def run_in_vm(
    argv: Sequence[str],
    *,
    env: Mapping[str, str] | None = None,
    cwd: str | os.PathLike[str] | None = None,
    timeout_s: float = DEFAULT_TIMEOUT_S,
    image: VmImage | None = None,
    accel: Accel | None = None,
    echo: Callable[[str], None] | None = None,
    share: Path | None = None,
    systemd: rootfs.SystemdRoot | None = None,
) -> VmRun:
    """Boot the guest, run ``argv`` there (cwd default: the current directory) and power off.

    ``env`` defaults to :func:`guest_env`; ``echo`` receives each console line as it arrives;
    ``share`` (default: :func:`new_share`) is an empty directory the command may write results to.
    Raises :class:`VmError` (with the tail of the console) if the guest fails to boot, to set up
    vcan, or to report a status within ``timeout_s``. The command's own status is returned.

    With ``systemd`` the guest boots those layers with systemd as PID 1 and runs ``argv`` from a
    unit once ``multi-user.target`` is reached; ``cwd`` (default: the current directory) must then
    be inside the checkout, which is shared read-only at its own path.
    """
    image = image or build_image()
    accel = accel or choose_accel(image)
    share = share or new_share(image.cache)
    workdir = str(Path(cwd or os.getcwd()).resolve())
    if env is None:
        env = guest_env() if systemd is None else systemd_guest_env()
    script = guest.command_script(argv, dict(env), workdir)
    (share / "cmd.sh").write_text(script)
    spec = qemu.VmSpec(image.kernel.vmlinuz, image.initramfs, share, accel, cpus=_cpus())
    if systemd is not None:
        repo = _checkout_of(Path(workdir))
        spec = dataclasses.replace(
            spec,
            host_root=systemd.system,
            extra_append=("roadest.mode=systemd", f"roadest.repo={repo}"),
            extra_shares=(("project", systemd.project), ("repo", repo)),
        )
    serial_log = share / "serial.log"
    log.info("booting the VM (%s) for: %s", accel.value, " ".join(argv))
    console = _Console(serial_log, echo)
    start = time.monotonic()
    try:
        proc = subprocess.Popen(
            prioritised(qemu.command_line(spec)),
            stdin=subprocess.DEVNULL,
            stdout=subprocess.PIPE,
            stderr=subprocess.STDOUT,
        )
    except OSError as exc:
        raise VmError(f"cannot start {qemu.QEMU} (install qemu-system-x86): {exc}") from exc
    with proc:
        assert proc.stdout is not None
        reader = threading.Thread(target=console.read, args=(proc.stdout, start), daemon=True)
        reader.start()
        try:
            qemu_rc = proc.wait(timeout=timeout_s)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()
            reader.join(5)
            raise VmError(
                f"the VM did not finish within {timeout_s:.0f} s (log: {serial_log}):\n"
                f"{tail(console.text())}"
            ) from None
        reader.join(5)
    wall_s = time.monotonic() - start
    rc_file = share / "rc"
    if not rc_file.is_file():
        text = console.text()
        failed = [ln for ln in text.splitlines() if ln.startswith(guest.FAIL_MARKER)]
        what = failed[-1] if failed else f"the guest reported no exit status (qemu exit {qemu_rc})"
        raise VmError(f"{what} (log: {serial_log}):\n{tail(text)}")
    returncode = int(rc_file.read_text().strip())
    status = qemu.guest_status(qemu_rc)
    if status is not None and status != (returncode & 0x7F):
        log.warning("guest status %d in %s but %d at the exit port", returncode, rc_file, status)
    return VmRun(
        returncode,
        share,
        serial_log,
        accel,
        console.ready_s,
        console.ready_uptime_s,
        wall_s,
        console.multi_user_s,
    )


def _checkout_of(directory: Path) -> Path:
    """The checkout (the directory with ``pyproject.toml``) that ``directory`` is in."""
    for candidate in (directory, *directory.parents):
        if (candidate / "pyproject.toml").is_file():
            return candidate
    raise VmError(f"{directory} is not inside a checkout (no pyproject.toml above it)")


def _cpus() -> int:
    value = os.environ.get("ROADEST_VM_CPUS", "2")
    try:
        return max(1, int(value))
    except ValueError:
        raise VmError(f"ROADEST_VM_CPUS={value!r}: expected a whole number") from None


class _Console:
    """Collects the guest's serial console into a log file and notes when vcan is up."""

    def __init__(self, path: Path, echo: Callable[[str], None] | None) -> None:
        self.path = path
        self.echo = echo
        self.ready_s: float | None = None
        self.ready_uptime_s: float | None = None
        self.multi_user_s: float | None = None
        self._lines: list[str] = []

    def read(self, stream: object, start: float) -> None:
        with self.path.open("w") as out:
            for raw in stream:  # type: ignore[attr-defined]
                line = raw.decode("utf-8", "replace").rstrip("\r\n").replace("\r", "")
                if line.startswith(guest.READY_MARKER) and self.ready_s is None:
                    self.ready_s = time.monotonic() - start
                    self.ready_uptime_s = _uptime_field(line)
                    multi_user_us = _uptime_field(line, "multi_user_us=")
                    if multi_user_us is not None:
                        self.multi_user_s = multi_user_us / 1e6
                self._lines.append(line)
                out.write(line + "\n")
                out.flush()
                if self.echo is not None:
                    self.echo(line)

    def text(self) -> str:
        return "\n".join(self._lines)


def _uptime_field(line: str, key: str = "uptime=") -> float | None:
    for word in line.split():
        if word.startswith(key):
            try:
                return float(word.removeprefix(key))
            except ValueError:
                return None
    return None
