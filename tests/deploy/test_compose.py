"""docker/compose.yaml and docker/Dockerfile agree with the repository they are built from."""

from __future__ import annotations

import re
from pathlib import Path

import yaml

REPO = Path(__file__).resolve().parents[2]
DOCKER = REPO / "docker"


def _compose() -> dict:
    return yaml.safe_load((DOCKER / "compose.yaml").read_text())


def test_gateway_and_ecu_share_the_hosts_network_and_one_image():
    services = _compose()["services"]
    assert set(services) == {"gateway", "ecu"}
    assert {s["network_mode"] for s in services.values()} == {"host"}
    assert services["gateway"]["image"] == services["ecu"]["image"]
    build = services["gateway"]["build"]
    assert (DOCKER / build["context"] / build["dockerfile"]).resolve() == DOCKER / "Dockerfile"
    assert services["ecu"]["entrypoint"] == ["roadest-can", "ecu"]
    assert "entrypoint" not in services["gateway"]  # the image's: roadest-can gateway
    for service in services.values():
        assert "--bus" in service["command"]
        assert service["command"][service["command"].index("--bus") + 1] == "socketcan:vcan0"


def test_every_mounted_config_exists_and_is_what_the_command_reads():
    for name, service in _compose()["services"].items():
        mounts = {}
        for volume in service["volumes"]:
            source, target, *_mode = volume.split(":")
            if source.startswith("."):
                host = (DOCKER / source).resolve()
                assert host.exists(), f"{name}: {host} missing"
                mounts[target] = host
        for arg in service["command"]:
            for target, host in mounts.items():
                if arg.startswith(target + "/"):
                    assert (host / Path(arg).relative_to(target)).exists(), (name, arg)
                elif arg == target:
                    assert host.is_file(), (name, arg)
    assert any(a.startswith("/etc/roadest-can/") for a in _compose()["services"]["ecu"]["command"])


def test_dockerfile_copies_only_what_the_dockerignore_lets_through():
    ignore = (REPO / ".dockerignore").read_text().splitlines()
    allowed = {line[1:].rstrip("/") for line in ignore if line.startswith("!")}
    dockerfile = (DOCKER / "Dockerfile").read_text()
    copied = set()
    for match in re.finditer(r"^COPY (.+) \S+$", dockerfile, re.MULTILINE):
        if not match.group(1).startswith("--from="):  # from an earlier stage, not the context
            copied.update(match.group(1).split())
    assert copied <= allowed
    assert all((REPO / path).exists() for path in copied)
    assert ".venv" not in allowed and "vm-cache" not in allowed
