"""``roadest-can install-systemd`` into a temporary root."""

from __future__ import annotations

from pathlib import Path

import pytest

from roadest_can import resources
from roadest_can.cli import main
from roadest_can.systemd.install import UNIT_FILES

EXE = "/opt/roadest-can/bin/roadest-can"


@pytest.fixture
def config_source(tmp_path: Path) -> Path:
    path = tmp_path / "source-gateway.yaml"
    path.write_text("# the default gateway config\nbus: {interface: socketcan, channel: can0}\n")
    return path


def _install(root: Path, *extra: str) -> int:
    return main(["install-systemd", "--root", str(root), "--executable", EXE, *extra])


def test_install_puts_units_and_config_in_place(tmp_path, config_source, capsys):
    root = tmp_path / "root"
    assert _install(root, "--config", str(config_source), "--interface", "can1") == 0
    units = root / "etc/systemd/system"
    assert sorted(p.name for p in units.iterdir()) == sorted(UNIT_FILES)
    gateway = (units / "roadest-can.service").read_text()
    command = f"{EXE} gateway --config /etc/roadest-can/gateway.yaml --bus socketcan:can1"
    assert f"ExecStart={command}\n" in gateway
    assert "BindsTo=roadest-can-link@can1.service\n" in gateway
    assert "After=roadest-can-link@can1.service\n" in gateway
    settings = "".join(line for line in gateway.splitlines(True) if not line.startswith("#"))
    assert "can0" not in settings and "/usr/bin/roadest-can" not in settings
    link = (units / "roadest-can-link@.service").read_text()
    assert link == resources.config_path("systemd/roadest-can-link@.service").read_text()
    config = root / "etc/roadest-can/gateway.yaml"
    assert config.read_bytes() == config_source.read_bytes()
    assert (config.stat().st_mode & 0o777) == 0o644
    out = capsys.readouterr().out
    assert f"installed {config}" in out and "systemctl daemon-reload" in out


def test_reinstall_keeps_a_changed_config_and_refreshes_units(tmp_path, config_source, capsys):
    root = tmp_path / "root"
    assert _install(root, "--config", str(config_source)) == 0
    config = root / "etc/roadest-can/gateway.yaml"
    config.write_text("# edited on the vehicle\n")
    unit = root / "etc/systemd/system/roadest-can.service"
    unit.write_text("[Unit]\n# an older version\n")
    capsys.readouterr()
    assert _install(root, "--config", str(config_source)) == 0
    out = capsys.readouterr().out
    assert config.read_text() == "# edited on the vehicle\n"
    assert f"kept existing {config}" in out
    assert f"updated {unit}" in out and "Type=notify" in unit.read_text()
    assert "unchanged" in out  # the link unit was already current


def test_uninstall_removes_units_and_the_untouched_config(tmp_path, config_source, capsys):
    root = tmp_path / "root"
    assert _install(root, "--config", str(config_source)) == 0
    assert _install(root, "--config", str(config_source), "--uninstall") == 0
    assert not (root / "etc/roadest-can").exists()
    assert list((root / "etc/systemd/system").iterdir()) == []
    assert _install(root, "--uninstall") == 0
    assert "nothing installed" in capsys.readouterr().out


def test_uninstall_keeps_a_changed_config_unless_purged(tmp_path, config_source, capsys):
    root = tmp_path / "root"
    assert _install(root, "--config", str(config_source)) == 0
    config = root / "etc/roadest-can/gateway.yaml"
    config.write_text("# edited\n")
    assert _install(root, "--config", str(config_source), "--uninstall") == 0
    assert config.read_text() == "# edited\n"
    assert "--purge removes it" in capsys.readouterr().out
    assert _install(root, "--config", str(config_source), "--uninstall", "--purge") == 0
    assert not config.exists() and not config.parent.exists()


def test_default_config_is_the_packaged_gateway_yaml(tmp_path):
    root = tmp_path / "root"
    assert _install(root) == 0
    installed = root / "etc/roadest-can/gateway.yaml"
    assert installed.read_bytes() == resources.config_path("gateway.yaml").read_bytes()


@pytest.mark.parametrize(
    ("extra", "problem"),
    [
        (["--interface", "can0; rm -rf /"], "--interface"),
        (["--interface", "a-very-long-interface-name"], "--interface"),
        (["--executable", "relative/roadest-can"], "--executable"),
        (["--config", "/nonexistent/gateway.yaml"], "--config"),
    ],
)
def test_bad_arguments_fail_with_a_message(tmp_path, config_source, capsys, extra, problem):
    root = tmp_path / "root"
    args = ["install-systemd", "--root", str(root), "--config", str(config_source), *extra]
    assert main(args) == 2
    assert problem in capsys.readouterr().err
    assert not root.exists()
