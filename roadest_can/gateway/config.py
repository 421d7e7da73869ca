"""The gateway's typed configuration (``configs/gateway.yaml``), parsed and validated once at load.

One tree of frozen dataclasses, one per section: :class:`BusConfig`, :class:`LoopConfig`,
:class:`OutputConfig`, :class:`StateConfig`, the ``estimator`` section (an
:class:`~roadest_can.estimators.config.EstimatorConfig` for the one-wheel estimators, a
:class:`~roadest_can.vehicle.estimator.VehicleEkfConfig` with ``kind: vehicle_ekf``) and
:class:`InputsConfig`. Every error names the file, the key and the reason.
"""

from __future__ import annotations

import dataclasses
import enum
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import can

from roadest_can.errors import ConfigError
from roadest_can.estimators.config import EstimatorConfig
from roadest_can.estimators.kinds import EstimatorKind
from roadest_can.protocol.counter import CounterConfig
from roadest_can.protocol.dbc import cycle_time_s
from roadest_can.protocol.freshness import FreshnessConfig
from roadest_can.resources import config_path
from roadest_can.systemd.status_file import status_path
from roadest_can.typed_config import PARSE, build, load_yaml
from roadest_can.vehicle.estimator import VehicleEkfConfig


class ReceiveMode(enum.Enum):
    """How the gateway receives (``bus.receive``; gateway/buslink.py)."""

    LOOP = "loop"  #: the estimator loop reads the bus each tick
    THREAD = "thread"  #: a receive thread reads every frame into a queue the loop drains


@dataclass(frozen=True)
class BusConfig:
    interface: str = "socketcan"  #: python-can interface name (socketcan, virtual, ...)
    channel: str = "vcan0"
    fd: bool = False  #: open the bus CAN FD capable (our frames stay classic unless outputs.fd)
    bitrate: int | None = None  #: only for interfaces that set it themselves (not socketcan)
    receive: ReceiveMode = ReceiveMode.LOOP  #: :class:`ReceiveMode`
    #: ``loop``: most frames read in one tick (the rest wait in the bus for the next);
    #: ``thread``: frames buffered between the receive thread and the loop
    receive_queue: int = 8192
    send_timeout_s: float = 0.0  #: never wait for the bus when sending
    reconnect_initial_s: float = 0.1
    reconnect_max_s: float = 5.0

    def __post_init__(self) -> None:
        if self.interface not in can.VALID_INTERFACES:
            raise ConfigError(
                "gateway config",
                "bus.interface",
                f"unknown python-can interface {self.interface!r} (one of: "
                f"{', '.join(sorted(can.VALID_INTERFACES))})",
            )
        if not self.channel:
            raise ConfigError("gateway config", "bus.channel", "must not be empty")
        if self.receive_queue < 16:
            raise ConfigError("gateway config", "bus.receive_queue", "must be >= 16")
        if not 0 < self.reconnect_initial_s <= self.reconnect_max_s:
            raise ConfigError(
                "gateway config", "bus.reconnect_initial_s", "must be > 0 and <= reconnect_max_s"
            )


@dataclass(frozen=True)
class LoopConfig:
    rate_hz: float = 1000.0  #: estimator loop rate
    stats_interval_s: float = 10.0  #: one-line stats log period (0: never)
    startup_timeout_s: float = 30.0  #: how long to wait for the bus before READY=1 anyway
    #: ns, the loop thread's timer slack (Linux; 0: the kernel's default, 50 us): how much later
    #: than asked the kernel may end its sleeps
    timer_slack_ns: int = 1000

    def __post_init__(self) -> None:
        if not 1.0 <= self.rate_hz <= 10_000.0:
            raise ConfigError("gateway config", "loop.rate_hz", "must be within 1..10000 Hz")
        if self.stats_interval_s < 0:
            raise ConfigError("gateway config", "loop.stats_interval_s", "must be >= 0")
        if not 0 <= self.timer_slack_ns <= 50_000_000:
            raise ConfigError("gateway config", "loop.timer_slack_ns", "must be within 0..5e7 ns")


@dataclass(frozen=True)
class OutputConfig:
    #: s; default the DBC's GenMsgCycleTime of RoadEstimate (a value here overrides the DBC)
    road_estimate_period_s: float = field(default_factory=lambda: cycle_time_s("RoadEstimate"))
    #: s; default the DBC's GenMsgCycleTime of EstimatorStatus
    estimator_status_period_s: float = field(
        default_factory=lambda: cycle_time_s("EstimatorStatus")
    )
    fd: bool = False  #: send our frames as CAN FD (the bus must be fd too)
    converged_theta_std: float = 0.08  #: status CONVERGING while theta_std is above this
    #: s; after a gap between samples longer than this the filter restarts from the held theta
    #: alone (a shorter outage restarts it from its state of before: gateway/core.py)
    max_gap_s: float = 0.5
    #: s; an input silent longer than this (and than its freshness timeout) is an outage: the
    #: filter restarts after it (5 periods of a 100 Hz input; shorter hiccups are bridged)
    outage_s: float = 0.05

    def __post_init__(self) -> None:
        for name in ("road_estimate_period_s", "estimator_status_period_s", "outage_s"):
            if not getattr(self, name) > 0:
                raise ConfigError("gateway config", f"outputs.{name}", "must be > 0")


@dataclass(frozen=True)
class StateConfig:
    #: theta state file; default: $STATE_DIRECTORY/theta-state.json (systemd), else none
    file: str | None = None
    save_interval_s: float = 5.0  #: also saved periodically, so kill -9 loses at most this
    #: small JSON the health check reads; default: $ROADEST_CAN_STATUS_FILE, $RUNTIME_DIRECTORY/
    #: status.json, $STATE_DIRECTORY/status.json, else /run/roadest-can/status.json
    status_file: str | None = None
    status_interval_s: float = 1.0


@dataclass(frozen=True)
class InputsConfig:
    """The ``inputs`` section: ``dbc/roadest.dbc`` by default, or another vehicle's signal map
    (gateway/inputs.py builds the gate from it)."""

    #: signal-map YAML (another vehicle's DBC, configs/signal_maps/); relative paths are taken
    #: from the gateway config's directory
    signal_map: str | None = None
    freshness: FreshnessConfig = field(default_factory=FreshnessConfig)
    counter: CounterConfig = field(default_factory=CounterConfig)  #: roadest.dbc inputs only
    #: E2E data ID per message name (default: low byte of the frame id; roadest.dbc inputs only)
    data_ids: dict[str, int] = field(default_factory=dict)
    log_interval_s: float = 1.0  #: s, rate limit of rejection log lines, per reason


#: the ``estimator`` section: a one-wheel estimator's or the vehicle estimator's settings
EstimatorSection = EstimatorConfig | VehicleEkfConfig


def parse_estimator_section(mapping: Any, source: object, key: str) -> EstimatorSection:
    """The section's typed config, chosen by its ``kind`` (:class:`EstimatorKind`): the vehicle
    estimator's :class:`VehicleEkfConfig`, else a one-wheel estimator's
    :class:`EstimatorConfig` (default kind ``change_ekf``; an unknown kind is its error)."""
    try:
        kind = EstimatorKind(mapping.get("kind")) if isinstance(mapping, dict) else None
    except ValueError:
        kind = None  # not a kind: EstimatorConfig names the key and the kinds there are
    if kind is not None and kind.is_vehicle:
        return VehicleEkfConfig.from_mapping(mapping, source)
    return EstimatorConfig.from_mapping(mapping, source, key)


@dataclass(frozen=True)
class GatewayConfig:
    bus: BusConfig = field(default_factory=BusConfig)
    loop: LoopConfig = field(default_factory=LoopConfig)
    outputs: OutputConfig = field(default_factory=OutputConfig)
    state: StateConfig = field(default_factory=StateConfig)
    #: vehicle: a profile name of configs/vehicles/ or a YAML (a profile, or one-wheel
    #: parameters as configs/vehicle.yaml, the default)
    vehicle: str | None = None
    estimator: EstimatorSection = field(
        default_factory=EstimatorConfig, metadata={PARSE: parse_estimator_section}
    )
    inputs: InputsConfig = field(default_factory=InputsConfig)
    source: str = "<defaults>"  #: where it was loaded from (for messages)

    def with_bus(self, spec: str) -> GatewayConfig:
        """Override the bus with ``INTERFACE:CHANNEL`` (``socketcan:vcan0``, ``virtual:demo``)."""
        interface, sep, channel = spec.partition(":")
        if not sep or not interface or not channel:
            raise ConfigError("--bus", spec, "expected INTERFACE:CHANNEL, e.g. socketcan:vcan0")
        if interface not in can.VALID_INTERFACES:
            raise ConfigError(
                "--bus",
                spec,
                f"unknown python-can interface {interface!r} (one of: "
                f"{', '.join(sorted(can.VALID_INTERFACES))})",
            )
        return dataclasses.replace(
            self, bus=dataclasses.replace(self.bus, interface=interface, channel=channel)
        )

    def with_vehicle(self, vehicle: str) -> GatewayConfig:
        """Override the vehicle: a profile name (``compact_suv``) or a YAML path."""
        return dataclasses.replace(
            self,
            vehicle=str(Path(vehicle).resolve())
            if vehicle.endswith((".yaml", ".yml"))
            else vehicle,
        )

    def with_signal_map(self, path: str) -> GatewayConfig:
        """Override ``inputs.signal_map`` with a map file (taken as given, not config-relative)."""
        inputs = dataclasses.replace(self.inputs, signal_map=str(Path(path).resolve()))
        return dataclasses.replace(self, inputs=inputs)

    def state_file(self) -> Path | None:
        if self.state.file:
            return Path(os.path.expandvars(self.state.file))
        directory = os.environ.get("STATE_DIRECTORY")
        return Path(directory.split(":")[0]) / "theta-state.json" if directory else None

    def status_file(self) -> Path:
        """The file ``roadest-can health`` reads: from the config, else systemd's default."""
        if self.state.status_file:
            return Path(os.path.expandvars(self.state.status_file))
        return status_path()


def default_config_path() -> Path:
    return config_path("gateway.yaml")


def load_gateway_config(path: str | Path | None = None) -> GatewayConfig:
    """Load and validate a gateway YAML (default ``configs/gateway.yaml``)."""
    path = Path(path) if path is not None else default_config_path()
    mapping = load_yaml(path)
    if mapping is None:
        mapping = {}
    if not isinstance(mapping, dict):
        raise ConfigError(path, "<top level>", "expected a mapping of sections")
    mapping = dict(mapping, source=str(path))
    config = build(GatewayConfig, mapping, path)
    return config
