"""The real ``roadest-can gateway`` process: systemd notify protocol, SIGHUP reload, SIGTERM.

systemd's side is a real AF_UNIX datagram socket bound in tmp_path and handed to the gateway as
NOTIFY_SOCKET, with WATCHDOG_USEC set as systemd sets it. The bus is python-can's virtual one
(no traffic: these tests are about the process, not the estimate).
"""

from __future__ import annotations

import os
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import pytest
import yaml

from roadest_can.resources import config_path

WATCHDOG_USEC = 300_000  # keep-alive expected every 150 ms


class NotifySocket:
    def __init__(self, path: Path) -> None:
        self.sock = socket.socket(socket.AF_UNIX, socket.SOCK_DGRAM)
        self.sock.bind(str(path))
        self.messages: list[tuple[float, str]] = []

    def wait_for(self, text: str, timeout_s: float) -> bool:
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            if any(text in m for _, m in self.messages):
                return True
            self.sock.settimeout(max(0.01, deadline - time.monotonic()))
            try:
                data = self.sock.recv(4096)
            except TimeoutError:
                continue
            self.messages.append((time.monotonic(), data.decode()))
        return any(text in m for _, m in self.messages)

    def drain_for(self, seconds: float) -> None:
        self.wait_for("\0never\0", seconds)

    def close(self) -> None:
        self.sock.close()


def write_config(path: Path, tmp: Path, **loop: object) -> None:
    config = yaml.safe_load(config_path("gateway.yaml").read_text())
    config["bus"].update(interface="virtual", channel=f"proc-{os.getpid()}")
    config["loop"].update(stats_interval_s=1.0, **loop)
    config["state"] = {
        "file": str(tmp / "theta-state.json"),
        "status_file": str(tmp / "status.json"),
        "status_interval_s": 0.2,
    }
    path.write_text(yaml.safe_dump(config))


@pytest.fixture
def gateway(tmp_path):
    cfg = tmp_path / "gateway.yaml"
    write_config(cfg, tmp_path)
    notify = NotifySocket(tmp_path / "notify.sock")
    env = dict(os.environ, NOTIFY_SOCKET=str(tmp_path / "notify.sock"),
               WATCHDOG_USEC=str(WATCHDOG_USEC))  # fmt: skip
    stderr = (tmp_path / "stderr.txt").open("w")
    proc = subprocess.Popen(
        [sys.executable, "-m", "roadest_can", "gateway", "--config", str(cfg)],
        env=env, stderr=stderr, stdout=subprocess.DEVNULL,
    )  # fmt: skip
    yield proc, notify, cfg, tmp_path
    if proc.poll() is None:
        proc.kill()
        proc.wait()
    stderr.close()
    notify.close()


def log_text(tmp_path: Path) -> str:
    return (tmp_path / "stderr.txt").read_text()


@pytest.mark.slow
def test_notify_reload_and_stop(gateway):
    proc, notify, cfg, tmp = gateway
    assert notify.wait_for("READY=1", 60), log_text(tmp)

    # keep-alive from the loop at half of WATCHDOG_USEC
    notify.drain_for(1.5)
    beats = [t for t, m in notify.messages if "WATCHDOG=1" in m]
    assert len(beats) >= 5
    gaps = sorted(b - a for a, b in zip(beats, beats[1:], strict=False))
    assert 0.1 < gaps[len(gaps) // 2] < 0.3  # median interval: 150 ms nominal

    health = subprocess.run(
        [sys.executable, "-m", "roadest_can", "health", "--status-file", str(tmp / "status.json")],
        capture_output=True, text=True,
    )  # fmt: skip
    assert health.returncode == 0, health.stdout

    # a broken config is rejected and the old one kept
    good = cfg.read_text()
    cfg.write_text("bus: [this is not: a mapping\n")
    proc.send_signal(signal.SIGHUP)
    deadline = time.monotonic() + 10
    while "config reload rejected" not in log_text(tmp) and time.monotonic() < deadline:
        time.sleep(0.05)
    assert "config reload rejected" in log_text(tmp)
    assert proc.poll() is None
    n_beats = sum("WATCHDOG=1" in m for _, m in notify.messages)
    notify.drain_for(0.5)
    assert sum("WATCHDOG=1" in m for _, m in notify.messages) > n_beats  # still alive

    # a good one is applied, with RELOADING=1 ... READY=1 around it
    cfg.write_text(good.replace("stats_interval_s: 1.0", "stats_interval_s: 2.0"))
    proc.send_signal(signal.SIGHUP)
    assert notify.wait_for("RELOADING=1", 10)
    deadline = time.monotonic() + 10
    while "config reloaded" not in log_text(tmp) and time.monotonic() < deadline:
        time.sleep(0.05)
    assert "config reloaded" in log_text(tmp)

    # SIGTERM: STOPPING=1 and a clean exit, promptly
    t0 = time.monotonic()
    proc.send_signal(signal.SIGTERM)
    assert proc.wait(timeout=10) == 0
    assert time.monotonic() - t0 < 5
    assert notify.wait_for("STOPPING=1", 2)
    assert "stopped:" in log_text(tmp)
