"""Build docker/Dockerfile with podman and smoke-test the image (``make test-container``).

No registry is reachable and ``podman run`` is not permitted here, so: the base image is made
locally (``debootstrap --variant=minbase bookworm``, imported as ``debian:bookworm-slim``; the
rootfs tarball is cached in ``vm-cache/container/`` and is also the base of the systemd guest's
root, ``tools/roadest_vm/rootfs.py``), the build runs with ``--isolation chroot`` on
the vfs driver in a temporary storage root, and the image is exercised by ``podman create`` +
``podman mount`` + ``chroot`` with the image's user and environment.
"""

from __future__ import annotations

import json
import os
import re
import shutil
import signal
import socket
import subprocess
import time
import uuid
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import IO

import pytest

from roadest_can import __version__
from roadest_can.buildinfo import COMPILED_MODULES
from roadest_can.systemd.status_file import ServiceState, ServiceStatus, write_status
from roadest_vm.cache import cache_dir
from roadest_vm.rootfs import base_tarball

pytestmark = pytest.mark.podman

REPO = Path(__file__).resolve().parents[2]
BASE_IMAGE = "docker.io/library/debian:bookworm-slim"
IMAGE = "localhost/roadest-can:test"
#: debian slim 77 MB + python3 + numpy and the other runtime wheels; scipy alone would add 100+
MAX_IMAGE_MB = 300
# candump -L: "(1.000000) vcan0 123#DEADBEEF"
CANDUMP_LINE = re.compile(r"^\(\d+\.\d+\) \S+ [0-9A-F]{3,8}#[0-9A-F]*$")


def _run(cmd: list[str], timeout_s: float = 600, **kwargs) -> subprocess.CompletedProcess[str]:
    result = subprocess.run(
        cmd, capture_output=True, text=True, timeout=timeout_s, check=False, **kwargs
    )
    if result.returncode != 0:
        raise AssertionError(
            f"{' '.join(cmd)} exited {result.returncode}\n{result.stdout[-3000:]}\n"
            f"{result.stderr[-3000:]}"
        )
    return result


@dataclass
class Podman:
    storage: Path
    runroot: Path

    def cmd(self, *args: str) -> list[str]:
        base = ["podman", "--root", str(self.storage), "--runroot", str(self.runroot)]
        return [*base, "--storage-driver", "vfs", *args]

    def __call__(self, *args: str, timeout_s: float = 600) -> str:
        return _run(self.cmd(*args), timeout_s).stdout


def _build_args() -> list[str]:
    """Give pip inside the build the CA bundle and index this host uses (a proxy here)."""
    args: list[str] = []
    ca_bundle = os.environ.get("PIP_CERT") or "/etc/ssl/certs/ca-certificates.crt"
    if Path(ca_bundle).is_file():
        args += ["--build-arg", "PIP_CERT=/run/build-ca/ca.crt"]
        args += ["-v", f"{ca_bundle}:/run/build-ca/ca.crt:ro"]
    if os.environ.get("PIP_INDEX_URL"):
        args += ["--build-arg", f"PIP_INDEX_URL={os.environ['PIP_INDEX_URL']}"]
    return args


@pytest.fixture(scope="module")
def podman(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Podman]:
    """podman on a storage root of its own, removed afterwards (vfs trees take gigabytes)."""
    for tool in ("podman", "debootstrap"):
        assert shutil.which(tool), f"{tool} missing: `make test-container` installs it"
    assert os.geteuid() == 0, "debootstrap, podman mount and chroot need root (sudo make ...)"
    work = tmp_path_factory.mktemp("podman")
    yield Podman(work / "storage", work / "run")
    shutil.rmtree(work, ignore_errors=True)


@pytest.fixture(scope="module")
def image(podman: Podman) -> dict:
    tarball = base_tarball(cache_dir() / "container")
    podman("import", str(tarball), BASE_IMAGE)
    podman(
        "build",
        "--isolation",
        "chroot",
        "--format",
        "docker",  # OCI images drop HEALTHCHECK
        "--layers=false",  # vfs copies the whole tree per layer: one commit is much faster
        *_build_args(),
        "-f",
        str(REPO / "docker" / "Dockerfile"),
        "-t",
        IMAGE,
        str(REPO),
        timeout_s=1200,
    )
    return json.loads(podman("image", "inspect", IMAGE))[0]


@dataclass
class Rootfs:
    """The image's file system, mounted, with a way to run its programs as the image would."""

    path: Path
    env: list[str]
    userspec: str

    def command(self, *argv: str) -> list[str]:
        chroot = ["chroot", f"--userspec={self.userspec}", str(self.path)]
        return [*chroot, "/usr/bin/env", "-i", *self.env, *argv]

    def popen(self, log: IO[str], *argv: str) -> subprocess.Popen[str]:
        return subprocess.Popen(self.command(*argv), stdout=log, stderr=log, text=True)

    def run(self, *argv: str, check: bool = True) -> subprocess.CompletedProcess[str]:
        cmd = self.command(*argv)
        if check:
            return _run(cmd, timeout_s=300)
        return subprocess.run(cmd, capture_output=True, text=True, timeout=300, check=False)


@pytest.fixture(scope="module")
def rootfs(podman: Podman, image: dict) -> Iterator[Rootfs]:
    container = podman("create", IMAGE).strip()
    mount = Path(podman("mount", container).strip())
    user, _, group = image["Config"]["User"].partition(":")
    uid, gid = _ids(mount, user, group or user)
    try:
        yield Rootfs(mount, image["Config"]["Env"], f"{uid}:{gid}")
    finally:
        podman("umount", container)
        podman("rm", "-f", container)


def _ids(root: Path, user: str, group: str) -> tuple[int, int]:
    passwd = {
        line.split(":")[0]: int(line.split(":")[2])
        for line in (root / "etc/passwd").read_text().splitlines()
    }
    groups = {
        line.split(":")[0]: int(line.split(":")[2])
        for line in (root / "etc/group").read_text().splitlines()
    }
    return passwd[user], groups[group]


def test_image_runs_the_gateway_as_a_non_root_user(image):
    config = image["Config"]
    assert config["Entrypoint"] == ["roadest-can", "gateway"]
    assert config["Cmd"] == ["--config", "/etc/roadest-can/gateway.yaml"]
    assert config["User"] and config["User"].split(":")[0] not in ("root", "0")
    assert image["Healthcheck"]["Test"][:3] == ["CMD", "roadest-can", "health"]


def test_image_is_small(image):
    size_mb = image["Size"] / 1e6
    print(f"image size {size_mb:.0f} MB")
    assert size_mb < MAX_IMAGE_MB


def test_image_has_only_the_lean_runtime(rootfs):
    result = rootfs.run("python3", "-c", "import roadest_can, can, cantools, numpy, yaml")
    assert result.returncode == 0
    for extra in ("scipy", "matplotlib", "pytest"):
        probe = rootfs.run("python3", "-c", f"import {extra}", check=False)
        assert probe.returncode != 0, f"{extra} should not be in the runtime image"


def test_version_and_data_files(rootfs):
    version = rootfs.run("roadest-can", "--version").stdout.strip()
    n = len(COMPILED_MODULES)
    # the image's wheel is built with its hot path compiled (Dockerfile: ROADEST_CAN_COMPILE=1)
    assert version == f"roadest-can {__version__} (compiled hot path: {n} of {n} modules)"
    code = "from roadest_can import resources; print(resources.dbc_path())"
    dbc = rootfs.run("python3", "-c", code).stdout.strip()
    # the wheel's package resources, no ROADEST_CAN_DATA
    assert dbc.startswith("/opt/roadest-can/lib/") and dbc.endswith(
        "/roadest_can/data/dbc/roadest.dbc"
    )
    assert (rootfs.path / "etc/roadest-can/gateway.yaml").is_file()


def test_healthcheck_means_something(rootfs):
    """Unhealthy without a gateway; healthy once a running gateway's fresh status is there."""
    missing = rootfs.run("roadest-can", "health", check=False)
    assert missing.returncode == 1 and "no status file" in missing.stdout
    status_file = rootfs.path / "var/lib/roadest-can/status.json"
    stale = ServiceStatus(ServiceState.RUNNING, time.monotonic() - 60.0, time.time(), 1, "test")
    write_status(status_file, stale)
    assert rootfs.run("roadest-can", "health", check=False).returncode == 1
    fresh = ServiceStatus(ServiceState.RUNNING, time.monotonic(), time.time(), 1, "test")
    write_status(status_file, fresh)
    status_file.chmod(0o644)
    healthy = rootfs.run("roadest-can", "health", check=False)
    assert healthy.returncode == 0, healthy.stdout
    status_file.unlink()


def test_gateway_in_the_image_notifies_and_turns_healthy(rootfs, tmp_path):
    """The entrypoint as systemd or the container engine starts it, on an in-process bus."""
    # An abstract socket (the rootfs path is too long for a socket file); chroot shares the netns.
    name = f"roadest-can-test-{uuid.uuid4().hex}"
    with socket.socket(socket.AF_UNIX, socket.SOCK_DGRAM) as listener:
        listener.bind("\0" + name)
        listener.settimeout(120)  # guards against a hang only; nothing is timed
        log = (tmp_path / "gateway.log").open("w")
        gateway = rootfs.popen(
            log,
            f"NOTIFY_SOCKET=@{name}",
            "WATCHDOG_USEC=2000000",
            "roadest-can",
            "gateway",
            "--config",
            "/etc/roadest-can/gateway.yaml",
            "--bus",
            "virtual:container-test",
        )
        try:
            seen: list[str] = []
            while "READY=1" not in seen:
                seen += listener.recv(4096).decode().split("\n")
            while "WATCHDOG=1" not in seen:
                seen += listener.recv(4096).decode().split("\n")
            status_file = rootfs.path / "var/lib/roadest-can/status.json"
            while not status_file.exists():
                seen += listener.recv(4096).decode().split("\n")  # wait on the loop's cadence
            healthy = rootfs.run("roadest-can", "health", check=False)
            assert healthy.returncode == 0, healthy.stdout
            gateway.send_signal(signal.SIGTERM)
            while "STOPPING=1" not in seen:
                seen += listener.recv(4096).decode().split("\n")
            assert gateway.wait(timeout=60) == 0, (tmp_path / "gateway.log").read_text()
        finally:
            if gateway.poll() is None:
                gateway.kill()
                gateway.wait()
            log.close()
    stopped = rootfs.run("roadest-can", "health", check=False)
    # after a clean stop: unhealthy, saying it stopped, with the last stats (taken before the
    # bus closed)
    assert stopped.returncode == 1 and "stopped" in stopped.stdout, stopped.stdout
    (rootfs.path / "var/lib/roadest-can/status.json").unlink()


def test_short_replay_inside_the_image(rootfs):
    """The virtual ECU writes a log, the gateway's replay decodes it and writes its answers."""
    for command in ("gateway", "ecu", "replay"):
        rootfs.run("roadest-can", command, "--help")
    rootfs.run("roadest-can", "ecu", "--scenario", "paper", "--log", "/tmp/in.log")
    rootfs.run("roadest-can", "replay", "/tmp/in.log", "--out", "/tmp/out.log")
    for name in ("in.log", "out.log"):
        lines = (rootfs.path / "tmp" / name).read_text().splitlines()
        assert lines, f"{name} is empty"
        assert all(CANDUMP_LINE.match(line) for line in lines), lines[:3]
