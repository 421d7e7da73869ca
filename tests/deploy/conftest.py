"""Fixtures for the deployment tests: a real notify socket standing in for systemd."""

from __future__ import annotations

import socket
from collections.abc import Iterator
from pathlib import Path

import pytest


class NotifyListener:
    """An AF_UNIX datagram socket bound in a temporary directory, as systemd's notify socket is."""

    def __init__(self, path: Path) -> None:
        self.path = path
        self.sock = socket.socket(socket.AF_UNIX, socket.SOCK_DGRAM)
        self.sock.bind(str(path))
        # Like systemd: get the sender's credentials (NotifyAccess=main checks the pid).
        self.sock.setsockopt(socket.SOL_SOCKET, socket.SO_PASSCRED, 1)
        self.sock.setblocking(False)

    def env(self, **extra: str) -> dict[str, str]:
        return {"NOTIFY_SOCKET": str(self.path), **extra}

    def pending(self) -> list[tuple[int, list[str]]]:
        """Every datagram queued so far as (sender pid, assignments); empty if none was sent."""
        messages = []
        cred_size = socket.CMSG_SPACE(12)  # struct ucred: pid, uid, gid
        while True:
            try:
                data, ancdata, _flags, _addr = self.sock.recvmsg(4096, cred_size)
            except BlockingIOError:
                return messages
            pid = -1
            for level, kind, payload in ancdata:
                if level == socket.SOL_SOCKET and kind == socket.SCM_CREDENTIALS:
                    pid = int.from_bytes(payload[:4], "little", signed=True)
            messages.append((pid, data.decode("utf-8").split("\n")))

    def assignments(self) -> list[list[str]]:
        return [items for _pid, items in self.pending()]

    def close(self) -> None:
        self.sock.close()


@pytest.fixture
def notify_listener(tmp_path: Path) -> Iterator[NotifyListener]:
    path = tmp_path / "notify.sock"
    assert len(str(path)) < 108, "AF_UNIX path too long; shorten the test name"
    listener = NotifyListener(path)
    yield listener
    listener.close()
