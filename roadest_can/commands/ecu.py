"""``roadest-can ecu``: the virtual ECU (simulated wheel) on a bus in real time, or into a log.

A scenario with ``kind: car`` (``configs/scenarios/car_*.yaml``) runs the four-wheel car of
:mod:`roadest_can.carsim` instead: ``--vehicle`` is then a vehicle profile (a name in
``configs/vehicles/`` or a path; default the scenario's ``vehicle``) and the frames are the car's
own (its DBC's layout, its foreign traffic) plus the simulator's truth.
"""

from __future__ import annotations

import argparse
import dataclasses
import logging
import signal
import threading

import can

from roadest_can.argtypes import (
    fraction,
    frame_rate,
    log_channel,
    nonneg_float,
    positive_float,
    seed,
    timestamp_s,
)
from roadest_can.carsim.scenario import is_car_scenario, load_car_scenario
from roadest_can.carsim.traffic import generate as car_generate
from roadest_can.ecu.faults import FaultConfig, FaultInjector
from roadest_can.ecu.player import play_realtime, write_log
from roadest_can.ecu.traffic import TrafficConfig, generate
from roadest_can.errors import BusError, ConfigError, UsageError
from roadest_can.outfile import check_outputs
from roadest_can.physics.params import load_vehicle_params
from roadest_can.physics.scenario import load_scenario
from roadest_can.vehicle.profile import load_vehicle_profile, vehicle_profile_path

log = logging.getLogger(__name__)


def add_subparser(subparsers: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    parser = subparsers.add_parser(
        "ecu",
        help="virtual ECU: play a scenario's wheel frames onto a bus or into a candump log",
        description=__doc__,
    )
    parser.add_argument("--scenario", default="paper", help="scenario name or YAML path")
    parser.add_argument("--bus", default="socketcan:vcan0", help="INTERFACE:CHANNEL (real time)")
    parser.add_argument("--log", metavar="OUT.log", help="write a candump -L log instead, fast")
    parser.add_argument(
        "--vehicle",
        help="vehicle parameter YAML (default configs/vehicle.yaml); for a car scenario a vehicle "
        "profile name or path (default: the scenario's)",
    )
    parser.add_argument(
        "--rate", type=positive_float, metavar="HZ", help="input frame rate (lower it)"
    )
    parser.add_argument(
        "--noise-variance", type=nonneg_float, metavar="R", help="override the scenario R"
    )
    parser.add_argument("--seed", type=seed, help="override the scenario's noise seed")
    parser.add_argument(
        "--start-time", type=timestamp_s, default=0.0, help="first timestamp of --log"
    )
    parser.add_argument(
        "--channel", type=log_channel, default=None, help="channel name written into --log"
    )
    parser.add_argument(
        "--max-late",
        type=nonneg_float,
        default=0.005,
        metavar="S",
        help="skip a frame the player is more than this late for (default 5 ms; raise it on a "
        "slow or emulated machine)",
    )
    faults = parser.add_argument_group("fault injection (fractions of input frames)")
    faults.add_argument("--drop", type=fraction, default=0.0)
    faults.add_argument("--corrupt-crc", type=fraction, default=0.0)
    faults.add_argument("--skip-counter", type=fraction, default=0.0)
    faults.add_argument("--repeat-counter", type=fraction, default=0.0)
    faults.add_argument("--freeze-omega", nargs=2, type=nonneg_float, metavar=("FROM_S", "UNTIL_S"))
    faults.add_argument(
        "--foreign-load",
        type=frame_rate,
        default=0.0,
        metavar="FPS",
        help="foreign frames per second",
    )
    faults.add_argument("--fault-seed", type=seed, default=FaultConfig.seed)
    parser.set_defaults(func=run)


def _split_bus(spec: str) -> tuple[str, str]:
    interface, sep, channel = spec.partition(":")
    if not sep or not interface or not channel:
        raise ConfigError("--bus", spec, "expected INTERFACE:CHANNEL, e.g. socketcan:vcan0")
    try:
        log_channel(channel)  # also the channel written into --log when --channel is not given
    except argparse.ArgumentTypeError as exc:
        raise ConfigError("--bus", spec, f"channel {exc}") from None
    return interface, channel


#: Hz; the highest input rate: more wheel-speed frames than a CAN bus could carry is a typo
MAX_INPUT_RATE_HZ = 10_000.0


def _open_bus(spec: str, interface: str, channel: str) -> can.BusABC:
    try:
        return can.Bus(interface=interface, channel=channel)
    except (can.CanError, OSError, ValueError) as exc:
        raise BusError(f"cannot open {spec}: {exc}") from None


#: one-wheel options a car run does not take (its faults are the scenario's sensor quirks)
_ONE_WHEEL_ONLY = ("rate", "noise_variance", "freeze_omega")
_ONE_WHEEL_FAULTS = ("drop", "corrupt_crc", "skip_counter", "repeat_counter", "foreign_load")


def run_car(args: argparse.Namespace) -> int:
    """The four-wheel car of a ``kind: car`` scenario, into a log or onto a bus in real time."""
    for key in _ONE_WHEEL_ONLY + _ONE_WHEEL_FAULTS:
        value = getattr(args, key)
        if value not in (None, 0.0):
            flag = "--" + key.replace("_", "-")
            raise ConfigError(args.scenario, flag, "a one-wheel option: a car scenario has none")
    scenario = load_car_scenario(args.scenario)
    if args.seed is not None:
        scenario = dataclasses.replace(scenario, seed=args.seed)
    profile_path = vehicle_profile_path(args.vehicle or scenario.vehicle)
    profile = load_vehicle_profile(profile_path)
    if args.log:
        inputs = [("--scenario", scenario.source), ("--vehicle", str(profile_path))]
        check_outputs([("--log", args.log)], inputs)
    interface, channel = _split_bus(args.bus)
    out_channel = args.channel or channel
    frames = car_generate(scenario, profile, start_time_s=args.start_time, channel=out_channel)
    if args.log:
        count = write_log(frames, args.log, out_channel)
        log.info("wrote %d frames of %s (%s) to %s", count, scenario.name, profile.name, args.log)
        return 0
    playlist = list(frames)  # simulate first, then play (see run()); then open the bus
    bus = _open_bus(args.bus, interface, channel)
    stop = threading.Event()
    signal.signal(signal.SIGTERM, lambda *_: stop.set())
    signal.signal(signal.SIGINT, lambda *_: stop.set())
    try:
        log.info(
            "virtual car ECU playing %s (%s) on %s (%.1f s, %d frames)",
            scenario.name,
            profile.name,
            args.bus,
            scenario.duration_s,
            len(playlist),
        )
        counts = play_realtime(playlist, bus, stop, max_late_s=args.max_late)
    finally:
        bus.shutdown()
    log.info("virtual car ECU done: %s", counts)
    return 0


def run(args: argparse.Namespace) -> int:
    if is_car_scenario(args.scenario):
        return run_car(args)
    if args.rate is not None and args.rate > MAX_INPUT_RATE_HZ:
        raise UsageError("--rate", f"must be at most {MAX_INPUT_RATE_HZ:g} Hz, got {args.rate:g}")
    scenario = load_scenario(args.scenario)
    if args.log:
        inputs = [("--scenario", scenario.source), ("--vehicle", args.vehicle)]
        check_outputs([("--log", args.log)], inputs)
    if args.freeze_omega is not None:
        begin_s, end_s = args.freeze_omega
        if not begin_s < end_s:
            raise UsageError(
                "--freeze-omega", f"FROM_S must be before UNTIL_S, got {begin_s:g} {end_s:g}"
            )
        if begin_s >= scenario.duration_s:
            end = f"{scenario.name} ({scenario.duration_s:g} s)"
            raise UsageError(
                "--freeze-omega", f"FROM_S {begin_s:g} is after the end of {end}: nothing freezes"
            )
    overrides = {}
    if args.noise_variance is not None:
        overrides["noise_variance"] = args.noise_variance
    if args.seed is not None:
        overrides["seed"] = args.seed
    if overrides:
        scenario = scenario.replace(**overrides)
    params = load_vehicle_params(args.vehicle)
    freeze = args.freeze_omega or (None, None)
    faults = FaultConfig(
        drop_fraction=args.drop,
        corrupt_crc_fraction=args.corrupt_crc,
        skip_counter_fraction=args.skip_counter,
        repeat_counter_fraction=args.repeat_counter,
        freeze_omega_from_s=freeze[0],
        freeze_omega_until_s=freeze[1],
        foreign_load_fps=args.foreign_load,
        seed=args.fault_seed,
    )
    injector = FaultInjector(faults)
    interface, channel = _split_bus(args.bus)
    traffic = TrafficConfig(
        input_rate_hz=args.rate, start_time_s=args.start_time, channel=args.channel or channel
    )
    frames = generate(scenario, params, traffic, injector=injector)
    if args.log:
        count = write_log(frames, args.log, traffic.channel)
        log.info(
            "wrote %d frames of %s to %s (faults: %s)",
            count,
            scenario.name,
            args.log,
            injector.counts,
        )
        return 0
    bus = _open_bus(args.bus, interface, channel)
    # Simulate first, then play: the plant must not have to keep real time itself (in an emulated
    # VM it cannot), and the frames' times must be the simulated ones.
    playlist = list(frames)
    stop = threading.Event()
    signal.signal(signal.SIGTERM, lambda *_: stop.set())
    signal.signal(signal.SIGINT, lambda *_: stop.set())
    try:
        log.info(
            "virtual ECU playing %s on %s (%.1f s)", scenario.name, args.bus, scenario.duration_s
        )
        counts = play_realtime(playlist, bus, stop, max_late_s=args.max_late)
    finally:
        bus.shutdown()
    log.info("virtual ECU done: %s; faults: %s", counts, injector.counts)
    return 0
