"""``roadest-can gateway``: the live estimator daemon on a CAN bus (systemd Type=notify)."""

from __future__ import annotations

import argparse

from roadest_can.argtypes import duration_s
from roadest_can.gateway.daemon import GatewayDaemon, apply_vehicle_flags, config_for


def add_subparser(subparsers: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    parser = subparsers.add_parser(
        "gateway", help="run the road-condition estimator on a CAN bus", description=__doc__
    )
    parser.add_argument("--config", help="gateway YAML (default configs/gateway.yaml)")
    parser.add_argument("--bus", help="INTERFACE:CHANNEL, overrides the config's bus")
    parser.add_argument("--vehicle", help="vehicle profile: a name in configs/vehicles/ or a YAML")
    parser.add_argument("--signal-map", help="signal-map YAML, overrides inputs.signal_map")
    parser.add_argument(
        "--duration",
        type=duration_s,
        metavar="S",
        help="stop after this many seconds (tests, demos)",
    )
    parser.add_argument("--check-config", action="store_true", help="validate the config and exit")
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    config, path = config_for(args.config, args.bus)
    config = apply_vehicle_flags(config, args.vehicle, args.signal_map)
    daemon = GatewayDaemon(config, path, bus_override=args.bus, max_runtime_s=args.duration)
    daemon.vehicle_flags = (args.vehicle, args.signal_map)
    if args.check_config:
        print(f"{path}: ok")
        return 0
    daemon.install_signal_handlers()
    return daemon.run()
