"""``roadest-can install-systemd``: put the systemd units and a default config in place, or remove.

Units go to ``<root>/etc/systemd/system/``, the config to ``<root>/etc/roadest-can/gateway.yaml``
(never overwritten). Nothing is started: the command prints the ``systemctl`` lines to run.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from roadest_can import resources
from roadest_can.errors import ConfigError
from roadest_can.gateway.config import load_gateway_config
from roadest_can.systemd.install import (
    GATEWAY_UNIT,
    UNIT_INTERFACE,
    InstallPlan,
    default_executable,
    install,
    uninstall,
)


def add_subparser(subparsers: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    parser = subparsers.add_parser(
        "install-systemd",
        help="install (or --uninstall) the systemd units and a default config",
        description=__doc__,
    )
    parser.add_argument(
        "--root",
        "--prefix",
        type=Path,
        default=Path("/"),
        metavar="DIR",
        help="install under DIR instead of / (a staging tree or an image root)",
    )
    parser.add_argument(
        "--interface",
        default=UNIT_INTERFACE,
        help=f"CAN interface for the gateway and the link unit (default {UNIT_INTERFACE})",
    )
    parser.add_argument(
        "--executable",
        default=None,
        metavar="PATH",
        help="roadest-can as seen on the target machine (default: this installation's script)",
    )
    parser.add_argument(
        "--config",
        type=Path,
        default=None,
        metavar="FILE",
        help="the config to install (default: the packaged configs/gateway.yaml)",
    )
    parser.add_argument("--uninstall", action="store_true", help="remove the units")
    parser.add_argument(
        "--purge",
        action="store_true",
        help="with --uninstall: remove the config even if it was changed",
    )
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    config_source = args.config or _default_config(required=not args.uninstall)
    if not args.uninstall and not config_source.is_file():
        raise ConfigError(config_source, "--config", "not a file")
    if not args.uninstall:  # a config the gateway cannot read must not be installed as its own
        load_gateway_config(config_source)
    plan = InstallPlan(
        root=args.root,
        executable=args.executable or default_executable(),
        interface=args.interface,
        config_source=config_source,
    )
    if args.uninstall:
        done = uninstall(plan, purge=args.purge)
        print("\n".join(done) if done else f"nothing installed under {plan.root}")
        return 0
    for line in install(plan):
        print(line)
    link_unit = f"roadest-can-link@{plan.interface}.service"
    print(
        f"\nnext: systemctl daemon-reload && systemctl enable --now {GATEWAY_UNIT}\n"
        f"      ({GATEWAY_UNIT} pulls in {link_unit}; bitrate in "
        f"/etc/roadest-can/link-{plan.interface}.env, e.g. BITRATE=250000)"
    )
    return 0


def _default_config(required: bool) -> Path:
    try:
        return resources.config_path("gateway.yaml")
    except ConfigError:
        if required:
            raise
        # uninstall: any installed config then counts as changed, and is kept
        return Path("/nonexistent/gateway.yaml")
