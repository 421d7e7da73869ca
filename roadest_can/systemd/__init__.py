"""Running under a service manager: the systemd notify protocol and the health status file."""

from roadest_can.systemd.notify import Notifier, Watchdog, watchdog_interval_s
from roadest_can.systemd.status_file import (
    ServiceState,
    ServiceStatus,
    assess,
    read_status,
    status_path,
    write_status,
)

__all__ = [
    "Notifier",
    "ServiceState",
    "ServiceStatus",
    "Watchdog",
    "assess",
    "read_status",
    "status_path",
    "watchdog_interval_s",
    "write_status",
]
