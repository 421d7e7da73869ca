"""Is a native SocketCAN ``vcan0`` usable on this machine (then the vcan tests need no VM)?"""

from __future__ import annotations

import socket
from pathlib import Path


def native_vcan_problem(
    channel: str = "vcan0", sys_net: Path = Path("/sys/class/net")
) -> str | None:
    """None if ``channel`` exists and an AF_CAN raw socket binds to it, else why not."""
    if not hasattr(socket, "AF_CAN"):
        return "this Python has no socket.AF_CAN"
    if not (sys_net / channel).exists():
        return f"no network interface {channel} ({sys_net / channel} missing)"
    try:
        with socket.socket(socket.AF_CAN, socket.SOCK_RAW, socket.CAN_RAW) as sock:
            sock.bind((channel,))
    except OSError as exc:
        return f"cannot bind an AF_CAN raw socket to {channel}: {exc}"
    return None
