"""Signal maps: reading wheel speed and torque from another vehicle's own DBC.

A signal map is a YAML file (or a mapping inside the gateway's config)::

    dbc: ../../dbc/examples/toyota_like.dbc   # relative to the YAML file
    dbc_strict: true                          # cantools' consistency checks
    wheel_radius_m: 0.31                      # m; converts km/h and m/s to rad/s
    omega:
      message: WHEEL_SPEEDS
      signals: [WHEEL_SPEED_RL, WHEEL_SPEED_RR]   # one wheel, or the mean of several
      unit: km/h                                   # km/h | m/s | rpm | rad/s
      counter: null            # or a signal name, or {signal: C, max_delta: 3, sync_frames: 1}
      checksum: null           # or {signal: CHECKSUM, algorithm: sum | xor | autosar_profile2}
      period_s: null           # s; null: learned from the traffic
    torque:                    # optional: without it the estimate is DEGRADED
      message: ENGINE
      signals: [ENGINE_TORQUE]
      unit: N m                # N m | kN m
      gear_ratio: 12.5         # wheel torque = signal x gear_ratio / driven_wheels
      driven_wheels: 2

:func:`load_signal_map` validates every name against the DBC; errors name the file, the key and
the problem.
"""

from __future__ import annotations

import math
import os
import re
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from cantools.database import Database
from cantools.database.can.message import Message

from roadest_can.errors import ConfigError
from roadest_can.protocol.checksum import ALGORITHMS
from roadest_can.protocol.counter import CounterConfig
from roadest_can.protocol.dbc import load_dbc
from roadest_can.protocol.kinds import WHEEL_KINDS, InputKind
from roadest_can.yamlfile import load_yaml

#: wheel-speed units and their factor to rad/s (``None``: divide by the wheel radius)
OMEGA_UNITS = ("km/h", "m/s", "rpm", "rad/s")
#: s, the range of a message period a map may give (``period_s``)
MIN_PERIOD_S, MAX_PERIOD_S = 1e-4, 60.0
#: the largest calibration gain and overall gear ratio a map may give (beyond: a typo)
MAX_GAIN = 1e6
MAX_GEAR_RATIO = 1000.0
#: torque units and their factor to N m
TORQUE_UNITS = {"N m": 1.0, "Nm": 1.0, "kN m": 1000.0}


@dataclass(frozen=True)
class CounterSpec:
    signal: str
    config: CounterConfig


@dataclass(frozen=True)
class ChecksumSpec:
    signal: str
    algorithm: str
    #: data ID for ``autosar_profile2`` (None: low byte of the frame id)
    data_id: int | None = None


@dataclass(frozen=True)
class InputMap:
    """Where one input (``omega`` or ``torque``) is found and how it becomes SI."""

    kind: InputKind
    message: str
    signals: tuple[str, ...]
    unit: str
    #: SI value = factor_to_si x mean(signal values)
    factor_to_si: float
    counter: CounterSpec | None = None
    checksum: ChecksumSpec | None = None
    #: s; None: learned
    period_s: float | None = None


@dataclass(frozen=True)
class SignalMap:
    source: str
    dbc_path: Path
    database: Database
    wheel_radius_m: float
    omega: InputMap
    torque: InputMap | None

    def inputs(self) -> tuple[InputMap, ...]:
        return (self.omega,) if self.torque is None else (self.omega, self.torque)


_TOP_KEYS = {"dbc", "dbc_strict", "wheel_radius_m", "omega", "torque"}
_INPUT_KEYS = {"message", "signals", "signal", "unit", "counter", "checksum", "period_s"}
_TORQUE_KEYS = _INPUT_KEYS | {"gear_ratio", "driven_wheels"}


class _Reader:
    """Typed access to a mapping, with errors that name the file and the dotted key."""

    def __init__(self, source: str) -> None:
        self.source = source

    def fail(self, key: str, problem: str) -> ConfigError:
        return ConfigError(self.source, key, problem)

    def mapping(self, value: Any, key: str, allowed: set[str]) -> Mapping[str, Any]:
        if not isinstance(value, Mapping):
            raise self.fail(key or "document", f"expected a mapping, got {type(value).__name__}")
        unknown = sorted(set(map(str, value)) - allowed)
        if unknown:
            where = f"{key}.{unknown[0]}" if key else unknown[0]
            raise self.fail(where, f"unknown key (allowed: {', '.join(sorted(allowed))})")
        return value

    def string(self, value: Any, key: str) -> str:
        if not isinstance(value, str) or not value:
            raise self.fail(key, f"expected a non-empty string, got {value!r}")
        return value

    def number(self, value: Any, key: str, *, positive: bool = True) -> float:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise self.fail(key, f"expected a number, got {value!r}")
        number = float(value)
        if not math.isfinite(number) or (positive and number <= 0):
            raise self.fail(
                key, f"expected a finite {'positive ' if positive else ''}number, got {value!r}"
            )
        return number

    def period(self, value: Any, key: str) -> float:
        """A message period: within 0.1 ms .. 60 s (a CAN frame every 1e-300 s or once in
        1e300 s would make its timeout never, or always, trip)."""
        period = self.number(value, key)
        if not MIN_PERIOD_S <= period <= MAX_PERIOD_S:
            raise self.fail(
                key, f"must be within {MIN_PERIOD_S:g}..{MAX_PERIOD_S:g} s, got {value!r}"
            )
        return period

    def at_most(self, value: Any, key: str, limit: float) -> float:
        """A finite positive number, at most ``limit``."""
        number = self.number(value, key)
        if number > limit:
            raise self.fail(key, f"must be at most {limit:g}, got {value!r}")
        return number

    def integer(self, value: Any, key: str, low: int, high: int) -> int:
        if isinstance(value, bool) or not isinstance(value, int) or not low <= value <= high:
            raise self.fail(key, f"expected an integer in {low}..{high}, got {value!r}")
        return value


def _message(read: _Reader, db: Database, name: str, key: str, dbc: Path) -> Message:
    try:
        return db.get_message_by_name(name)
    except KeyError:
        known = ", ".join(sorted(m.name for m in db.messages)[:20])
        raise read.fail(key, f"no message {name!r} in {dbc} (has: {known})") from None


def _signal_names(read: _Reader, message: Message, names: list[str], key: str, dbc: Path) -> None:
    known = {s.name for s in message.signals}
    for i, name in enumerate(names):
        if name not in known:
            raise read.fail(
                f"{key}[{i}]" if key.endswith("signals") else key,
                f"no signal {name!r} in message {message.name} of {dbc}"
                f" (has: {', '.join(sorted(known))})",
            )


def _integer_signal(read: _Reader, message: Message, name: str, key: str) -> None:
    signal = message.get_signal_by_name(name)
    if signal.scale != 1 or signal.offset != 0 or signal.is_signed or signal.is_float:
        raise read.fail(key, f"signal {name!r} must be an unsigned integer (factor 1, offset 0)")


def _counter(
    read: _Reader, value: Any, key: str, message: Message, dbc: Path
) -> CounterSpec | None:
    if value is None:
        return None
    if isinstance(value, str):
        value = {"signal": value}
    spec = read.mapping(value, key, {"signal", "max_delta", "sync_frames"})
    name = read.string(spec.get("signal"), f"{key}.signal")
    _signal_names(read, message, [name], f"{key}.signal", dbc)
    _integer_signal(read, message, name, f"{key}.signal")
    modulus = 1 << message.get_signal_by_name(name).length
    if modulus < 4:
        raise read.fail(f"{key}.signal", f"a {modulus}-value counter cannot detect a sequence")
    max_delta = read.integer(
        spec.get("max_delta", min(3, modulus // 2)), f"{key}.max_delta", 1, modulus - 1
    )
    sync = read.integer(spec.get("sync_frames", 1), f"{key}.sync_frames", 0, 1000)
    return CounterSpec(name, CounterConfig(modulus=modulus, max_delta=max_delta, sync_frames=sync))


def _checksum(
    read: _Reader, value: Any, key: str, message: Message, dbc: Path
) -> ChecksumSpec | None:
    if value is None:
        return None
    spec = read.mapping(value, key, {"signal", "algorithm", "data_id"})
    name = read.string(spec.get("signal"), f"{key}.signal")
    _signal_names(read, message, [name], f"{key}.signal", dbc)
    _integer_signal(read, message, name, f"{key}.signal")
    algorithm = read.string(spec.get("algorithm"), f"{key}.algorithm")
    if algorithm not in ALGORITHMS:
        raise read.fail(
            f"{key}.algorithm", f"unknown {algorithm!r} (known: {', '.join(ALGORITHMS)})"
        )
    data_id = spec.get("data_id")
    if data_id is not None:
        data_id = read.integer(data_id, f"{key}.data_id", 0, 255)
    if algorithm == "autosar_profile2":
        signal = message.get_signal_by_name(name)
        if signal.length != 8 or signal.start not in (0, 7):
            raise read.fail(f"{key}.signal", "autosar_profile2 needs an 8-bit checksum in byte 0")
    return ChecksumSpec(name, algorithm, data_id)


def _input(
    read: _Reader, value: Any, kind: InputKind, db: Database, dbc: Path, radius_m: float
) -> InputMap:
    key = kind.map_key
    spec = read.mapping(value, key, _TORQUE_KEYS if kind is InputKind.TORQUE else _INPUT_KEYS)
    message = _message(
        read, db, read.string(spec.get("message"), f"{key}.message"), f"{key}.message", dbc
    )
    if "signal" in spec and "signals" in spec:
        raise read.fail(f"{key}.signals", "give either 'signal' or 'signals', not both")
    raw = spec.get("signals", [spec["signal"]] if "signal" in spec else None)
    if not isinstance(raw, list) or not raw:
        raise read.fail(f"{key}.signals", f"expected a non-empty list of signal names, got {raw!r}")
    names = [read.string(n, f"{key}.signals[{i}]") for i, n in enumerate(raw)]
    _signal_names(read, message, names, f"{key}.signals", dbc)
    unit = read.string(spec.get("unit"), f"{key}.unit")
    if kind is InputKind.OMEGA:
        if unit not in OMEGA_UNITS:
            raise read.fail(f"{key}.unit", f"unknown {unit!r} (known: {', '.join(OMEGA_UNITS)})")
        factor = {
            "km/h": 1.0 / (3.6 * radius_m),
            "m/s": 1.0 / radius_m,
            "rpm": 2.0 * math.pi / 60.0,
            "rad/s": 1.0,
        }[unit]
    else:
        if unit not in TORQUE_UNITS:
            raise read.fail(f"{key}.unit", f"unknown {unit!r} (known: {', '.join(TORQUE_UNITS)})")
        gear = read.number(spec.get("gear_ratio", 1.0), f"{key}.gear_ratio", positive=False)
        if gear == 0.0:
            raise read.fail(f"{key}.gear_ratio", "must not be 0")
        wheels = read.integer(spec.get("driven_wheels", 1), f"{key}.driven_wheels", 1, 8)
        factor = TORQUE_UNITS[unit] * gear / wheels
    period = spec.get("period_s")
    return InputMap(
        kind=kind,
        message=message.name,
        signals=tuple(names),
        unit=unit,
        factor_to_si=factor,
        counter=_counter(read, spec.get("counter"), f"{key}.counter", message, dbc),
        checksum=_checksum(read, spec.get("checksum"), f"{key}.checksum", message, dbc),
        period_s=None if period is None else read.period(period, f"{key}.period_s"),
    )


def signal_map_from_mapping(
    data: Any, source: str | os.PathLike[str], base_dir: str | os.PathLike[str] | None = None
) -> SignalMap:
    """Build and validate a :class:`SignalMap` from parsed YAML; ``source`` names it in errors."""
    read = _Reader(str(source))
    top = read.mapping(data, "", _TOP_KEYS)
    for required in ("dbc", "wheel_radius_m", "omega"):
        if top.get(required) is None:
            raise read.fail(required, "missing")
    dbc = Path(read.string(top["dbc"], "dbc"))
    if not dbc.is_absolute():
        dbc = Path(base_dir if base_dir is not None else Path(source).parent) / dbc
    strict = top.get("dbc_strict", True)
    if not isinstance(strict, bool):
        raise read.fail("dbc_strict", f"expected true or false, got {strict!r}")
    db = load_dbc(dbc, strict=strict)
    radius = read.number(top["wheel_radius_m"], "wheel_radius_m")
    omega = _input(read, top["omega"], InputKind.OMEGA, db, dbc, radius)
    torque_raw = top.get("torque")
    torque = (
        None if torque_raw is None else _input(read, torque_raw, InputKind.TORQUE, db, dbc, radius)
    )
    if torque is not None and torque.message == omega.message:
        raise read.fail("torque.message", "must differ from omega.message (one input per frame)")
    return SignalMap(str(source), dbc, db, radius, omega, torque)


def load_signal_map(path: str | os.PathLike[str]) -> SignalMap:
    """Read and validate the one-wheel signal-map YAML file at ``path``."""
    signal_map = load_any_signal_map(path)
    if isinstance(signal_map, VehicleSignalMap):
        raise ConfigError(
            path, "wheel_speeds", "a vehicle map (per-wheel inputs), not a one-wheel map"
        )
    return signal_map


def load_any_signal_map(path: str | os.PathLike[str]) -> SignalMap | VehicleSignalMap:
    """Read a signal map: a vehicle map when it has ``wheel_speeds``, else a one-wheel map."""
    data = _read_yaml(path)
    if isinstance(data, Mapping) and "wheel_speeds" in data:
        return vehicle_signal_map_from_mapping(data, path)
    return signal_map_from_mapping(data, path)


def _read_yaml(path: str | os.PathLike[str]) -> Any:
    path = Path(path)
    return load_yaml(path)


# ------------------------------------------------------------------------------ vehicle maps
#: wheel-speed units: (factor, angular). Linear units give m/s at the wheel as the ABS ECU
#: computed it with its nominal radius; angular ones are multiplied by the profile's radius.
WHEEL_UNITS: dict[str, tuple[float, bool]] = {
    "km/h": (1.0 / 3.6, False),
    "m/s": (1.0, False),
    "rpm": (2.0 * math.pi / 60.0, True),
    "rad/s": (1.0, True),
}
ACCEL_UNITS = {"m/s^2": 1.0, "m/s2": 1.0, "g": 9.80665}
FORCE_UNITS = {"N": 1.0, "kN": 1000.0}
SPEED_UNITS = {"km/h": 1.0 / 3.6, "m/s": 1.0}
#: the inputs of a vehicle map and their unit tables (``wheel_*`` use :data:`WHEEL_UNITS`)
VEHICLE_KINDS: dict[InputKind, dict[str, float]] = {
    InputKind.ACCEL_X: ACCEL_UNITS,
    InputKind.DRIVE_FORCE: FORCE_UNITS,
    InputKind.DRIVE_TORQUE: TORQUE_UNITS,
    InputKind.BRAKE_PRESSED: {"bool": 1.0},
    InputKind.BRAKE_PRESSURE: {"bar": 1.0, "raw": 1.0},
    InputKind.VEHICLE_SPEED: SPEED_UNITS,
}
_VEHICLE_TOP_KEYS = {"dbc", "dbc_strict", "vehicle", "wheel_speeds"} | {
    k.value for k in VEHICLE_KINDS
}
_VEHICLE_INPUT_KEYS = {"message", "signal", "unit", "counter", "checksum", "period_s", "range"}
_WHEEL_EXTRA_KEYS = {"fault_signal"}
_EXTRA_KEYS = {
    InputKind.DRIVE_TORQUE: {"gear_ratio", "gear_signal", "gear_ratios", "efficiency"},
    InputKind.BRAKE_PRESSURE: {"gain"},
}


@dataclass(frozen=True)
class VehicleInput:
    """One signal of a vehicle map: SI value = ``factor_to_si`` x decoded value.

    Wheel speeds with ``angular`` units are multiplied by the profile's rolling radius in the
    gate; ``low``/``high`` bound the decoded value (the map's ``range``, else the DBC's).
    """

    kind: InputKind
    message: str
    signal: str
    unit: str
    factor_to_si: float
    low: float
    high: float
    angular: bool = False
    fault_signal: str | None = None  #: wheel: a non-zero value marks the wheel speed invalid
    #: drive torque: overall ratio engine -> wheels (fixed) ...
    gear_ratio: float | None = None
    #: ... or a gear signal in the same message and the overall ratio of each gear value
    gear_signal: str | None = None
    gear_ratios: tuple[tuple[int, float], ...] = ()
    counter: CounterSpec | None = None
    checksum: ChecksumSpec | None = None
    period_s: float | None = None


@dataclass(frozen=True)
class VehicleSignalMap:
    """A map of a production car's bus: per-wheel speeds, acceleration, drive, brake, speed."""

    source: str
    dbc_path: Path
    database: Database
    #: vehicle profile named by the map (path or name; None: the gateway config's)
    vehicle: str | None
    inputs: tuple[VehicleInput, ...]

    def kinds(self) -> tuple[InputKind, ...]:
        return tuple(i.kind for i in self.inputs)

    def wheel_kinds(self) -> tuple[InputKind, ...]:
        return tuple(i.kind for i in self.inputs if i.kind.is_wheel)

    def get(self, kind: InputKind) -> VehicleInput | None:
        for inp in self.inputs:
            if inp.kind == kind:
                return inp
        return None

    def by_message(self) -> dict[str, tuple[VehicleInput, ...]]:
        out: dict[str, list[VehicleInput]] = {}
        for inp in self.inputs:
            out.setdefault(inp.message, []).append(inp)
        return {name: tuple(group) for name, group in out.items()}


def _vehicle_input(
    read: _Reader, value: Any, kind: InputKind, db: Database, dbc: Path
) -> VehicleInput:
    key = kind.map_key
    wheel = kind.is_wheel
    extra = _WHEEL_EXTRA_KEYS if wheel else _EXTRA_KEYS.get(kind, set())
    spec = read.mapping(value, key, _VEHICLE_INPUT_KEYS | extra)
    message = _message(
        read, db, read.string(spec.get("message"), f"{key}.message"), f"{key}.message", dbc
    )
    name = read.string(spec.get("signal"), f"{key}.signal")
    _signal_names(read, message, [name], f"{key}.signal", dbc)
    units = {u: f for u, (f, _) in WHEEL_UNITS.items()} if wheel else VEHICLE_KINDS[kind]
    default_unit = "bool" if kind is InputKind.BRAKE_PRESSED else None
    unit = read.string(spec.get("unit", default_unit), f"{key}.unit")
    if unit not in units:
        raise read.fail(f"{key}.unit", f"unknown {unit!r} (known: {', '.join(units)})")
    factor = units[unit]
    angular = wheel and WHEEL_UNITS[unit][1]
    signal = message.get_signal_by_name(name)
    low = -math.inf if signal.minimum is None else float(signal.minimum)
    high = math.inf if signal.maximum is None else float(signal.maximum)
    if "range" in spec:
        rng = spec["range"]
        if not isinstance(rng, list) or len(rng) != 2:
            raise read.fail(f"{key}.range", f"expected [low, high], got {rng!r}")
        low = read.number(rng[0], f"{key}.range[0]", positive=False)
        high = read.number(rng[1], f"{key}.range[1]", positive=False)
        if not low < high:
            raise read.fail(f"{key}.range", "need low < high")
    fault = spec.get("fault_signal")
    if fault is not None:
        fault = read.string(fault, f"{key}.fault_signal")
        _signal_names(read, message, [fault], f"{key}.fault_signal", dbc)
    gear_ratio = gear_signal = None
    gear_ratios: tuple[tuple[int, float], ...] = ()
    if kind is InputKind.DRIVE_TORQUE:
        efficiency = read.number(spec.get("efficiency", 1.0), f"{key}.efficiency")
        if efficiency > 1.0:
            raise read.fail(f"{key}.efficiency", "must be in (0, 1]")
        factor *= efficiency
        if ("gear_ratio" in spec) == ("gear_signal" in spec):
            raise read.fail(f"{key}.gear_ratio", "give either gear_ratio or gear_signal")
        if "gear_ratio" in spec:
            gear_ratio = read.at_most(spec["gear_ratio"], f"{key}.gear_ratio", MAX_GEAR_RATIO)
        else:
            gear_signal = read.string(spec["gear_signal"], f"{key}.gear_signal")
            _signal_names(read, message, [gear_signal], f"{key}.gear_signal", dbc)
            ratios = read.mapping(
                spec.get("gear_ratios"),
                f"{key}.gear_ratios",
                {str(k) for k in (spec.get("gear_ratios") or {})},
            )
            if not ratios:
                raise read.fail(
                    f"{key}.gear_ratios", "needed with gear_signal: {gear value: ratio}"
                )
            pairs = []
            for gear, ratio in ratios.items():
                # an integer, or its digits (a key 1.5 must not become gear 1)
                integral = isinstance(gear, int) and not isinstance(gear, bool)
                if not (integral or (isinstance(gear, str) and re.fullmatch(r"-?\d+", gear))):
                    raise read.fail(f"{key}.gear_ratios.{gear}", "gear values are integers")
                ratio_key = f"{key}.gear_ratios.{gear}"
                pairs.append((int(gear), read.at_most(ratio, ratio_key, MAX_GEAR_RATIO)))
            gear_ratios = tuple(sorted(pairs))
    if kind is InputKind.BRAKE_PRESSURE:
        factor *= read.at_most(spec.get("gain", 1.0), f"{key}.gain", MAX_GAIN)
    period = spec.get("period_s")
    return VehicleInput(
        kind=kind,
        message=message.name,
        signal=name,
        unit=unit,
        factor_to_si=factor,
        low=low,
        high=high,
        angular=angular,
        fault_signal=fault,
        gear_ratio=gear_ratio,
        gear_signal=gear_signal,
        gear_ratios=gear_ratios,
        counter=_counter(read, spec.get("counter"), f"{key}.counter", message, dbc),
        checksum=_checksum(read, spec.get("checksum"), f"{key}.checksum", message, dbc),
        period_s=None if period is None else read.period(period, f"{key}.period_s"),
    )


def vehicle_signal_map_from_mapping(
    data: Any, source: str | os.PathLike[str], base_dir: str | os.PathLike[str] | None = None
) -> VehicleSignalMap:
    """Build and validate a :class:`VehicleSignalMap`; ``source`` names it in errors.

    Inputs that share a message must agree on its counter, checksum and period rules.
    """
    read = _Reader(str(source))
    top = read.mapping(data, "", _VEHICLE_TOP_KEYS)
    if top.get("dbc") is None:
        raise read.fail("dbc", "missing")
    base = Path(base_dir if base_dir is not None else Path(source).parent)
    dbc = Path(read.string(top["dbc"], "dbc"))
    if not dbc.is_absolute():
        dbc = base / dbc
    strict = top.get("dbc_strict", True)
    if not isinstance(strict, bool):
        raise read.fail("dbc_strict", f"expected true or false, got {strict!r}")
    db = load_dbc(dbc, strict=strict)
    vehicle = top.get("vehicle")
    if vehicle is not None:
        vehicle = read.string(vehicle, "vehicle")
        if vehicle.endswith((".yaml", ".yml")) and not Path(vehicle).is_absolute():
            vehicle = str(base / vehicle)
    wheels = read.mapping(top.get("wheel_speeds"), "wheel_speeds", {"fl", "fr", "rl", "rr"})
    if not wheels:
        raise read.fail("wheel_speeds", "needs at least one of fl, fr, rl, rr")
    inputs = []
    for wheel, kind in zip(("fl", "fr", "rl", "rr"), WHEEL_KINDS, strict=True):
        if wheels.get(wheel) is not None:
            inputs.append(_vehicle_input(read, wheels[wheel], kind, db, dbc))
    if not inputs:
        raise read.fail("wheel_speeds", "needs at least one of fl, fr, rl, rr")
    for kind in VEHICLE_KINDS:
        if top.get(kind.value) is not None:
            inputs.append(_vehicle_input(read, top[kind.value], kind, db, dbc))
    if any(i.kind is InputKind.DRIVE_FORCE for i in inputs) and any(
        i.kind is InputKind.DRIVE_TORQUE for i in inputs
    ):
        raise read.fail("drive_torque", "give drive_force or drive_torque, not both")
    rules: dict[str, tuple[InputKind, Any]] = {}
    for inp in inputs:
        rule = (inp.counter, inp.checksum, inp.period_s)
        if inp.message in rules and rules[inp.message][1] != rule:
            raise read.fail(
                inp.kind.map_key,
                f"counter/checksum/period_s differ from {rules[inp.message][0]}'s for message "
                f"{inp.message}",
            )
        rules.setdefault(inp.message, (inp.kind, rule))
    return VehicleSignalMap(str(source), dbc, db, vehicle, tuple(inputs))
