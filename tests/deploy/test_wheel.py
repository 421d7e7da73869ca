"""The built wheel, installed into a fresh venv away from the checkout, runs on its own data.

The wheel carries ``dbc/`` and ``configs/`` as package resources (``roadest_can/data/``, copied
by ``setup.py`` at build time): ``roadest-can replay`` of a small log needs no ``ROADEST_CAN_DATA``
and gives the same frames as the checkout does.
"""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

from roadest_vm import rootfs
from roadest_vm.cache import cache_dir

pytestmark = pytest.mark.slow

REPO = Path(__file__).resolve().parents[2]


def _run(argv: list[str], cwd: Path, env: dict[str, str]) -> subprocess.CompletedProcess[str]:
    done = subprocess.run(
        argv, cwd=cwd, env=env, capture_output=True, text=True, timeout=600, check=False
    )
    assert done.returncode == 0, f"{' '.join(argv)}:\n{done.stdout}\n{done.stderr}"
    return done


@pytest.fixture(scope="module")
def installed_wheel(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A venv in a temporary directory with the wheel and its runtime dependencies only."""
    work = tmp_path_factory.mktemp("wheel")
    wheel = rootfs.build_wheel(work / "dist", REPO)
    house = rootfs.wheelhouse(cache_dir(), wheel)
    venv = work / "venv"
    env = {k: v for k, v in os.environ.items() if k != "ROADEST_CAN_DATA"}
    _run([sys.executable, "-m", "venv", "--without-pip", str(venv)], work, env)
    pip = [sys.executable, "-m", "pip", "--python", str(venv / "bin" / "python"), "install"]
    _run([*pip, "-q", "--no-index", "--find-links", str(house), str(wheel)], work, env)
    return venv


def _clean_env(venv: Path) -> dict[str, str]:
    env = {k: v for k, v in os.environ.items() if not k.startswith(("ROADEST_", "PYTHON"))}
    env["PATH"] = f"{venv / 'bin'}:/usr/bin:/bin"
    env.pop("VIRTUAL_ENV", None)
    return env


def test_the_wheel_finds_its_data_as_package_resources(installed_wheel, tmp_path):
    code = "from roadest_can import resources; print(resources.data_root())"
    python = str(installed_wheel / "bin" / "python")
    root = Path(_run([python, "-c", code], tmp_path, _clean_env(installed_wheel)).stdout.strip())
    assert root.name == "data" and root.parent.name == "roadest_can", root
    assert installed_wheel in root.parents  # inside the venv, not the checkout
    for name in ("dbc/roadest.dbc", "configs/gateway.yaml", "configs/systemd/roadest-can.service"):
        assert (root / name).read_bytes() == (REPO / name).read_bytes(), name


def test_the_installed_wheel_replays_a_log_as_the_checkout_does(installed_wheel, tmp_path):
    env = _clean_env(installed_wheel)
    exe = str(installed_wheel / "bin" / "roadest-can")
    _run([exe, "ecu", "--scenario", "coast", "--log", "in.log"], tmp_path, env)
    _run([exe, "replay", "in.log", "--out", "wheel.log"], tmp_path, env)
    checkout = [sys.executable, "-m", "roadest_can", "replay", "in.log", "--out", "checkout.log"]
    _run(checkout, tmp_path, dict(os.environ))
    replayed = (tmp_path / "wheel.log").read_text()
    assert replayed.count("\n") > 10
    assert replayed == (tmp_path / "checkout.log").read_text()
