"""Hostile inputs for every command: the check of issue 13, made the way an outside tester would.

    .venv/bin/python scripts/hostile_inputs.py [--out docs/results/hostile_inputs.md]
        [--only SUBSTRING] [--fast] [--timeout 20]

Builds, in a temporary directory, hostile logs (empty, one line, UTF-16, binary, foreign traffic
only, CAN FD, extended, remote and error frames, equal timestamps, huge gaps, a non-ASCII
channel, symlink loops, a FIFO, /dev/zero ...), vehicle profiles (negative, zero, NaN, huge or
mistyped figures, unknown and duplicate keys, a billion-laughs YAML), signal maps (a message or
signal not in the DBC, a DBC that does not parse, a DBC that is a directory, binary or UTF-16),
car scenarios, status files and command lines for every subcommand of ``roadest-can --help``;
runs each as its own process (``python -m roadest_can ...``) with a timeout, and records the
exit status, the lines on stderr, whether a traceback was printed, whether an input changed
(sha256 before and after) and whether a partial output was left.

The rule (issue 13): each case ends within the timeout, and either fails with exit status 2 and
exactly one line on stderr that names the file, line or key (``needle``), or succeeds (exit 0,
no traceback, no warning) with a correct result (each such case's ``check``); ``health`` keeps
its documented exit status 1 and one ``unhealthy:`` line for a bad status file (Docker reserves
2 in health checks). No input file is ever changed; no half file is left under an output name.

Writes the case table to ``--out`` (markdown); exit status 1 when a case breaks the rule.
``tests/reliability/test_hostile_inputs.py`` runs the cases marked ``fast`` (``--fast``).
"""

from __future__ import annotations

import argparse
import hashlib
import math
import os
import re
import shlex
import signal
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

#: s, the default limit of each case (the issue's check runs each "with a timeout")
DEFAULT_TIMEOUT_S = 20.0
COMMAND = "python scripts/hostile_inputs.py --out docs/results/hostile_inputs.md"

Check = Callable[[Path, "Result"], str | None]


@dataclass(frozen=True)
class Case:
    """One hostile command line; ``IN/`` and ``OUT/`` in its arguments are the case directory's
    input and output folders."""

    group: str
    name: str
    args: tuple[str, ...]
    expect: str  #: "error" (exit 2, one line), "ok" (exit 0) or "unhealthy" (health: exit 1)
    needle: str = ""  #: the error line must contain it (the file, key or problem)
    check: Check | None = None  #: an "ok" case's result check: a problem, or None
    fast: bool = False  #: in the representative subset the unit test runs
    signal_after_s: float | None = None  #: send SIGTERM this long after the start
    signum: int = signal.SIGTERM
    timeout_s: float = DEFAULT_TIMEOUT_S


@dataclass
class Result:
    case: Case
    returncode: int | None  #: None: killed at the timeout
    stdout: str
    stderr: str
    wall_s: float
    changed: list[str]  #: inputs whose sha256 changed
    leftovers: list[str]  #: temporary ``.part`` files left in OUT/
    problem: str = ""  #: why the case breaks the rule ("" when it does not)

    @property
    def lines(self) -> list[str]:
        return self.stderr.splitlines()


# ------------------------------------------------------------------------------------ inputs
def _sha256(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def _regular_inputs(directory: Path) -> dict[str, str]:
    """sha256 of every regular file under ``directory`` (symlinks, FIFOs, devices skipped)."""
    out = {}
    for path in sorted(directory.rglob("*")):
        if path.is_symlink() or not path.is_file():
            continue
        out[str(path.relative_to(directory))] = _sha256(path)
    return out


def _write(path: Path, text: str | bytes) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    if isinstance(text, bytes):
        path.write_bytes(text)
    else:
        path.write_text(text, encoding="utf-8")


def _paper_log(path: Path, duration_s: float = 2.0, start_s: float = 1000.0) -> None:
    from roadest_can.ecu.player import write_log
    from roadest_can.ecu.traffic import TrafficConfig, generate
    from roadest_can.physics.params import load_vehicle_params
    from roadest_can.physics.scenario import load_scenario

    scenario = load_scenario("paper").replace(duration_s=duration_s)
    write_log(generate(scenario, load_vehicle_params(), TrafficConfig(start_time_s=start_s)), path)


CAR_SCENARIO = """\
kind: car
description: four seconds of the compact SUV, cruise then a firm brake (hostile-input base)
vehicle: compact_suv
duration_s: 4.0
seed: 13
v0_m_s: 16.667
road: {along: distance, theta: {start: 1.0}}
driver:
  - {action: cruise, for_s: 2.0, speed_kmh: 60.0}
  - {action: brake, for_s: 2.0, decel_m_s2: 4.0}
"""


def _car_log(path: Path, scenario: Path) -> None:
    from roadest_can.carsim.scenario import load_car_scenario
    from roadest_can.carsim.traffic import generate
    from roadest_can.ecu.player import write_log
    from roadest_can.vehicle.profile import load_vehicle_profile

    car = load_car_scenario(scenario)
    write_log(generate(car, load_vehicle_profile(car.vehicle), start_time_s=500.0), path)


def _retimed(lines: Sequence[str], stamp: Callable[[int, float], float]) -> str:
    out = []
    for i, line in enumerate(lines):
        head, rest = line.split(" ", 1)
        out.append(f"({stamp(i, float(head[1:-1])):.6f}) {rest}")
    return "\n".join(out) + "\n"


def build_inputs(root: Path) -> None:
    """Every hostile file of the cases, under ``root/in`` (``root/out`` is for outputs)."""
    from roadest_can.resources import data_path

    inp = root / "in"
    (root / "out").mkdir(parents=True)
    inp.mkdir(parents=True)
    _paper_log(inp / "paper.log")
    lines = (inp / "paper.log").read_text().splitlines()[:600]
    base = "\n".join(lines) + "\n"
    half = len(lines) // 2
    first, second = "\n".join(lines[:half]) + "\n", "\n".join(lines[half:]) + "\n"
    logs = inp / "logs"
    _write(logs / "ok.log", base)
    _write(logs / "empty.log", "")
    _write(logs / "one_line.log", lines[0] + "\n")
    _write(logs / "one_line_no_newline.log", lines[0])
    _write(logs / "blank_lines.log", "\n\n   \n")
    _write(logs / "utf16.log", base.encode("utf-16"))
    _write(logs / "binary.log", bytes(range(256)) * 64)
    _write(logs / "nul_bytes.log", b"\0" * 4096)
    _write(logs / "crlf.log", base.replace("\n", "\r\n"))
    _write(logs / "bad_byte.log", first.encode() + b"(1000.5) vcan0 100#EE\xff\xfe0F66\n")
    _write(logs / "truncated_line.log", first + lines[half][:15])
    _write(logs / "bad_hex.log", first + "(1000.5) vcan0 100#ZZ000F6612\n" + second)
    _write(logs / "id_9_digits.log", first + "(1000.5) vcan0 FFFFFFFFF#00\n" + second)
    _write(logs / "dlc_12.log", first + "(1000.5) vcan0 100#EE000F66121122334455667788\n" + second)
    _write(logs / "fd_70_bytes.log", first + "(1000.5) vcan0 100##0" + "AA" * 70 + "\n" + second)
    _write(logs / "huge_line.log", base + "(1001.0) vcan0 100#" + "A" * 4_000_000 + "\n")
    _write(logs / "fd_frames.log", re.sub(r" (10[01])#", r" \1##1", base))
    _write(logs / "extended_ids.log", re.sub(r" (10[01])#", r" 00000\1#", base))
    _write(logs / "remote_frames.log", re.sub(r" (10[01])#\S*", r" \1#R", base))
    errs = [
        f"{ln}\n({1000 + i * 1e-3:.6f}) vcan0 20000080#0000000000000000"
        for i, ln in enumerate(lines)
    ]
    _write(logs / "error_frames.log", "\n".join(errs) + "\n")
    _write(logs / "same_timestamp.log", _retimed(lines, lambda i, t: 1000.0))
    _write(logs / "gap_3h.log", _retimed(lines, lambda i, t: t + (10800.0 if i >= half else 0.0)))
    _write(logs / "step_back_1s.log", _retimed(lines, lambda i, t: t - (1.0 if i >= half else 0.0)))
    for name, stamp in (("inf", "inf"), ("nan", "nan"), ("1e300", "1e300"), ("negative", "-5.0")):
        _write(logs / f"stamp_{name}.log", first + f"({stamp}) vcan0 100#EE000F6612\n" + second)
    _write(logs / "stamps_all_inf.log", re.sub(r"^\([0-9.]+\)", "(inf)", base, flags=re.M))
    _write(logs / "non_ascii_channel.log", base.replace(" vcan0 ", " vcän0 "))
    _write(logs / "long_channel.log", base.replace(" vcan0 ", " " + "v" * 5000 + " ", 1))
    _write(logs / "ünïcødé ✓ name.log", base)
    car_yaml = inp / "car_short.yaml"
    _write(car_yaml, CAR_SCENARIO)
    _car_log(logs / "car.log", car_yaml)
    car_lines = (logs / "car.log").read_text().splitlines()
    foreign = [ln for ln in car_lines if " 0AA#" not in ln and " 024#" not in ln]
    _write(logs / "car_foreign_only.log", "\n".join(foreign[:800]) + "\n")
    import gzip

    _write(logs / "ok.log.gz", gzip.compress(base.encode()))
    _write(logs / "truncated.log.gz", gzip.compress(base.encode())[:700])
    _write(logs / "random.blf", bytes((i * 7919 + 13) % 256 for i in range(5000)))
    _write(logs / "text.blf", base)
    _write(logs / "random.asc", bytes((i * 31 + 7) % 256 for i in range(5000)))
    _write(logs / "garbage.trc", "this is not a trace file\n" * 20)
    (logs / "a_directory.log").mkdir()
    os.symlink("loop_b.log", logs / "loop_a.log")
    os.symlink("loop_a.log", logs / "loop_b.log")
    os.symlink("/dev/zero", logs / "dev_zero.log")
    os.mkfifo(logs / "fifo.log")
    long_dir = inp / "/".join(["d" * 200] * 19)
    long_dir.mkdir(parents=True)
    _write(long_dir / "deep.log", base)
    # a long log for the signal cases: the paper scenario ten times over (120 s, 250,000 frames)
    paper = (inp / "paper.log").read_text().splitlines()
    span = 12.0 + 1e-3
    long_lines = [
        ln for k in range(10) for ln in _retimed(paper, lambda i, t, k=k: t + k * span).splitlines()
    ]
    _write(logs / "long.log", "\n".join(long_lines) + "\n")

    dbc = data_path("dbc/vehicles/toyota_nodsu_pt_generated.dbc")
    _build_profiles(inp / "vehicles", data_path("configs/vehicles/compact_suv.yaml"))
    _build_maps(inp / "maps", dbc)
    _build_scenarios(inp / "scenarios", car_yaml)
    _build_status(inp / "status")
    _build_configs(inp / "configs")
    _write(inp / "paper.yaml", data_path("configs/scenarios/paper.yaml").read_text())
    _build_fleet_dir(root)


def _edit(text: str, key: str, line: str) -> str:
    """``text`` with its top-level (or two-space indented) ``key:`` line replaced by ``line``."""
    pattern = re.compile(rf"^(\s*){re.escape(key)}:.*$", re.M)
    assert pattern.search(text), key
    return pattern.sub(lambda m: m.group(1) + line, text, count=1)


PROFILE_EDITS = {
    "mass_negative": ("mass_kg", "mass_kg: -5"),
    "mass_zero": ("mass_kg", "mass_kg: 0"),
    "mass_nan": ("mass_kg", "mass_kg: .nan"),
    "mass_1e300": ("mass_kg", "mass_kg: 1e300"),
    "mass_string": ("mass_kg", "mass_kg: heavy"),
    "mass_list": ("mass_kg", "mass_kg: [1, 2]"),
    "mass_bool": ("mass_kg", "mass_kg: yes"),
    "radius_zero": ("wheel_radius_m", "wheel_radius_m: {front: 0, rear: 0.353}"),
    "radius_negative": ("wheel_radius_m", "wheel_radius_m: {front: -0.35, rear: 0.353}"),
    "radius_1e9": ("wheel_radius_m", "wheel_radius_m: {front: 1e9, rear: 1e9}"),
    "radius_scalar": ("wheel_radius_m", "wheel_radius_m: 0.35"),
    "radius_list": ("wheel_radius_m", "wheel_radius_m: [0.35, 0.35]"),
    "radius_inf": ("wheel_radius_m", "wheel_radius_m: {front: .inf, rear: 0.353}"),
    "inertia_1e30": ("wheel_inertia_kg_m2", "wheel_inertia_kg_m2: 1e30"),
    "cg_height_100m": ("cg_height_m", "cg_height_m: 100"),
    "wheelbase_1nm": ("wheelbase_m", "wheelbase_m: 1e-9"),
    "drag_area_1e12": ("drag_area_m2", "drag_area_m2: 1e12"),
    "load_share_1": ("front_load_share", "front_load_share: 1.0"),
    "theta_range_reversed": ("theta_range", "theta_range: [20, 0.8]"),
    "theta_range_map": ("theta_range", "theta_range: {lo: 1, hi: 2}"),
    "theta_range_1e300": ("theta_range", "theta_range: [0.8, 1e300]"),
    "driven_axle_middle": ("driven_axle", "driven_axle: middle"),
    "sigma0_1e300": ("sigma0", "sigma0: 1e300"),
    "contact_length_1e10": ("L", "L: 1e10"),
    "mu_s_below_mu_c": ("mu_s", "mu_s: 0.1"),
    "mu_s_1e6": ("mu_s", "mu_s: 1e6"),
    "tyre_list": ("tyre", "tyre: [1, 2]\nunused:"),
    "unknown_key": ("mass_kg", "mass_kg: 1735\nmass_lb: 3825"),
    "duplicate_key": ("mass_kg", "mass_kg: 1735\nmass_kg: 1800"),
    "name_integer": ("name", "name: 42"),
}

BILLION_LAUGHS = "".join(
    f"{chr(97 + i)}: &{chr(97 + i)} [" + ",".join([f"*{chr(96 + i)}"] * 9) + "]\n"
    if i
    else 'a: &a ["lol","lol","lol","lol","lol","lol","lol","lol","lol"]\n'
    for i in range(9)
)


def _build_profiles(folder: Path, base_path: Path) -> None:
    base = base_path.read_text()
    for name, (key, line) in PROFILE_EDITS.items():
        _write(folder / f"{name}.yaml", _edit(base, key, line))
    _write(folder / "empty.yaml", "")
    _write(folder / "null.yaml", "null\n")
    _write(folder / "a_list.yaml", "- 1\n- 2\n")
    _write(folder / "not_utf8.yaml", b"\xff\xfe\x00")
    _write(folder / "utf16.yaml", base.encode("utf-16"))
    _write(folder / "billion_laughs.yaml", BILLION_LAUGHS)
    _write(folder / "self_alias.yaml", base + "extra: &x [*x]\n")
    _write(folder / "no_suffix", base)
    (folder / "a_directory").mkdir()


def _map_text(dbc: Path | str, extra: str = "", strict: bool = False) -> str:
    return (
        f"dbc: {dbc}\n"
        f"dbc_strict: {'true' if strict else 'false'}\n"
        "vehicle: compact_suv\n"
        "wheel_speeds:\n"
        "  fl: {message: WHEEL_SPEEDS, signal: WHEEL_SPEED_FL, unit: km/h}\n"
        "  fr: {message: WHEEL_SPEEDS, signal: WHEEL_SPEED_FR, unit: km/h}\n"
        "  rl: {message: WHEEL_SPEEDS, signal: WHEEL_SPEED_RL, unit: km/h}\n"
        "  rr: {message: WHEEL_SPEEDS, signal: WHEEL_SPEED_RR, unit: km/h}\n"
        "accel_x: {message: KINEMATICS, signal: ACCEL_X, unit: m/s^2}\n" + extra
    )


def _build_maps(folder: Path, dbc: Path) -> None:
    dbc_text = dbc.read_text(encoding="cp1252")
    _write(folder / "binary.dbc", bytes((i * 7919 + 13) % 256 for i in range(5000)))
    _write(folder / "utf16.dbc", dbc_text.encode("utf-16"))
    _write(folder / "empty.dbc", "")
    _write(folder / "garbage.dbc", "hello world\n")
    _write(folder / "no_messages.dbc", 'VERSION ""\n\nNS_ :\n\nBS_:\n\nBU_:\n')
    (folder / "a_directory.dbc").mkdir()
    os.symlink("loop_b.dbc", folder / "loop_a.dbc")
    os.symlink("loop_a.dbc", folder / "loop_b.dbc")
    maps = {
        "ok": _map_text(dbc),
        "no_message": _map_text(dbc).replace("message: KINEMATICS", "message: NO_SUCH_MESSAGE"),
        "no_signal": _map_text(dbc).replace("signal: ACCEL_X", "signal: NO_SUCH_SIGNAL"),
        "dbc_directory": _map_text(folder / "a_directory.dbc"),
        "dbc_binary": _map_text(folder / "binary.dbc"),
        "dbc_utf16": _map_text(folder / "utf16.dbc"),
        "dbc_empty": _map_text(folder / "empty.dbc"),
        "dbc_garbage": _map_text(folder / "garbage.dbc"),
        "dbc_no_messages": _map_text(folder / "no_messages.dbc"),
        "dbc_dev_zero": _map_text("/dev/zero"),
        "dbc_symlink_loop": _map_text(folder / "loop_a.dbc"),
        "dbc_missing": _map_text(folder / "missing.dbc"),
        "dbc_integer": _map_text(42),
        "dbc_strict_overlap": _map_text(dbc, strict=True),
        "unit_furlongs": _map_text(dbc).replace("unit: m/s^2", "unit: furlongs"),
        "input_list": _map_text(dbc).replace(
            "accel_x: {message: KINEMATICS, signal: ACCEL_X, unit: m/s^2}", "accel_x: [1, 2]"
        ),
        "wheel_speeds_empty": _map_text(dbc).split("wheel_speeds:")[0] + "wheel_speeds: {}\n",
        "wheel_on_accel_message": _map_text(dbc).replace(
            "message: WHEEL_SPEEDS, signal: WHEEL_SPEED_FL", "message: KINEMATICS, signal: FOO"
        ),
        "vehicle_missing": _map_text(dbc).replace("vehicle: compact_suv", "vehicle: no_such_car"),
        "duplicate_input": _map_text(dbc, "accel_x: {message: KINEMATICS, signal: ACCEL_X}\n"),
        "gain_nan": _map_text(
            dbc,
            "brake_pressure: {message: BRAKE_MODULE, signal: BRAKE_PRESSURE, unit: raw, "
            "gain: .nan}\n",
        ),
        "gain_1e308": _map_text(
            dbc,
            "brake_pressure: {message: BRAKE_MODULE, signal: BRAKE_PRESSURE, unit: raw, "
            "gain: 1e308}\n",
        ),
        "period_1e300": _map_text(
            dbc, "vehicle_speed: {message: SPEED, signal: SPEED, unit: km/h, period_s: 1e300}\n"
        ),
        "period_negative": _map_text(
            dbc, "vehicle_speed: {message: SPEED, signal: SPEED, unit: km/h, period_s: -1}\n"
        ),
        "range_strings": _map_text(
            dbc, "vehicle_speed: {message: SPEED, signal: SPEED, unit: km/h, range: [a, b]}\n"
        ),
        "counter_on_float_signal": _map_text(
            dbc, "vehicle_speed: {message: SPEED, signal: SPEED, unit: km/h, counter: SPEED}\n"
        ),
        "checksum_md5": _map_text(
            dbc,
            "vehicle_speed: {message: SPEED, signal: SPEED, unit: km/h, "
            "checksum: {signal: CHECKSUM, algorithm: md5}}\n",
        ),
        "gear_ratio_key_1_5": _map_text(
            dbc,
            "drive_torque: {message: SPEED, signal: SPEED, unit: N m, gear_signal: SPEED, "
            "gear_ratios: {1.5: 2}}\n",
        ),
        "force_and_torque": _map_text(
            dbc,
            "drive_force: {message: SPEED, signal: SPEED, unit: N}\n"
            "drive_torque: {message: SPEED, signal: SPEED, unit: N m, gear_ratio: 3}\n",
        ),
        "unknown_key": _map_text(dbc, "wheel_speed_fl: {}\n"),
        "billion_laughs": BILLION_LAUGHS,
    }
    for name, text in maps.items():
        _write(folder / f"{name}.yaml", text)


SCENARIO_EDITS = {
    "duration_1e9": ("duration_s", "duration_s: 1e9"),
    "duration_zero": ("duration_s", "duration_s: 0"),
    "duration_nan": ("duration_s", "duration_s: .nan"),
    "v0_negative": ("v0_m_s", "v0_m_s: -10"),
    "speed_1e6_kmh": ("  - {action: cruise", "- {action: cruise, for_s: 2.0, speed_kmh: 1e6}"),
    "decel_1000": ("  - {action: brake", "- {action: brake, for_s: 2.0, decel_m_s2: 1000}"),
    "decel_negative": ("  - {action: brake", "- {action: brake, for_s: 2.0, decel_m_s2: -4}"),
    "theta_1e9": ("road", "road: {along: distance, theta: {start: 1e9}}"),
    "theta_zero": ("road", "road: {along: distance, theta: {start: 0}}"),
    "along_space": ("road", "road: {along: space, theta: {start: 1.0}}"),
    "action_fly": ("  - {action: cruise", "- {action: fly, for_s: 2.0}"),
    "driver_empty": ("driver", "driver: []\nunused:"),
    "seed_float": ("seed", "seed: 1.5"),
    "vehicle_missing": ("vehicle", "vehicle: no_such_car"),
    "unknown_key": ("seed", "seed: 13\nroad2: 1"),
}


def _build_scenarios(folder: Path, car_yaml: Path) -> None:
    base = car_yaml.read_text()
    for name, (key, line) in SCENARIO_EDITS.items():
        text = base
        if key.startswith("  - {"):
            pattern = re.compile(rf"^{re.escape(key)}.*$", re.M)
            text = pattern.sub("  " + line, text, count=1)
        else:
            text = _edit(base, key, line)
        _write(folder / f"{name}.yaml", text)
    extra = {
        "noise_1e9_kmh": "sensors: {wheel_speed_noise_kmh: 1e9}\n",
        "fault_wheel_xx": "faults:\n  - {kind: wheel_fault, wheel: xx, from_s: 1, until_s: 2}\n",
        "fault_reversed": "faults:\n  - {kind: drop, message: KINEMATICS, from_s: 3, until_s: 1}\n",
        "traffic_missing": "bus: {foreign_traffic: no_such_table}\n",
    }
    for name, text in extra.items():
        _write(folder / f"{name}.yaml", base + text)
    _write(folder / "billion_laughs.yaml", BILLION_LAUGHS)


def _status(state: str, mono: str, wall: str = "0", pid: str = "1") -> str:
    return (
        f'{{"state": "{state}", "updated_monotonic_s": {mono}, "updated_wall_s": {wall}, '
        f'"pid": {pid}}}\n'
    )


def _build_status(folder: Path) -> None:
    now = f"{time.monotonic():.3f}"  # the fresh case reads it with --max-age of a day
    _write(folder / "fresh.json", _status("running", now))
    _write(folder / "nan_time.json", _status("running", "NaN"))
    _write(folder / "future_time.json", _status("running", f"{time.monotonic() + 3600.0:.3f}"))
    _write(folder / "inf_time.json", _status("running", "Infinity"))
    _write(folder / "string_time.json", _status("running", f'"{now}"'))
    _write(folder / "bool_time.json", _status("running", "true"))
    _write(folder / "nan_wall.json", _status("running", now, wall="NaN"))
    _write(folder / "not_json.json", "state=running\n")
    _write(folder / "a_list.json", "[1, 2]\n")
    _write(folder / "empty.json", "")
    _write(folder / "state_bogus.json", _status("dancing", now))
    os.mkfifo(folder / "fifo.json")
    (folder / "a_directory.json").mkdir()


def _build_configs(folder: Path) -> None:
    _write(folder / "signal_map_list.yaml", "inputs:\n  signal_map: [1]\n")
    _write(folder / "vehicle_directory.yaml", f"vehicle: {folder}\n")
    _write(folder / "rate_1e9.yaml", "loop:\n  rate_hz: 1e9\n")
    _write(folder / "billion_laughs.yaml", BILLION_LAUGHS)
    _write(folder / "deep.yaml", "[" * 5000)


# ------------------------------------------------------------------------------------ checks
def _frames(path: Path) -> int:
    from roadest_can.canlog import iter_log

    return sum(1 for _ in iter_log(path))


def out_log(name: str, at_least: int = 1, also: str = "") -> Check:
    """The replay output OUT/``name`` reads back as a candump log with ``at_least`` frames, and
    the summary on stderr says ``also``."""

    def check(root: Path, result: Result) -> str | None:
        path = root / "out" / name
        if not path.is_file():
            return f"no output {name}"
        try:
            count = _frames(path)
        except Exception as exc:  # the output must read back: any failure is the finding
            return f"output {name} does not read back: {type(exc).__name__}: {exc}"
        if count < at_least:
            return f"output {name} has {count} frames, expected at least {at_least}"
        if also and also not in result.stderr:
            return f"summary lacks {also!r}"
        return None

    return check


def says(text: str, stream: str = "stderr") -> Check:
    def check(root: Path, result: Result) -> str | None:
        got = getattr(result, stream)
        return None if text in got else f"{stream} lacks {text!r}"

    return check


def no_file(name: str) -> Check:
    def check(root: Path, result: Result) -> str | None:
        return f"{name} exists" if (root / "out" / name).exists() else None

    return check


def fleet_rows(good: int, bad: Sequence[str]) -> Check:
    """fleet.md lists each bad log by name; the good logs' outputs are there."""

    def check(root: Path, result: Result) -> str | None:
        md = root / "out" / "fleet" / "fleet.md"
        if not md.is_file():
            return "no fleet.md"
        text = md.read_text()
        missing = [name for name in bad if name not in text]
        if missing:
            return f"fleet.md does not name {missing}"
        done = list((root / "out" / "fleet" / "logs").glob("*"))
        if len(done) != good:
            return f"{len(done)} logs replayed, expected {good}"
        return None

    return check


# ------------------------------------------------------------------------------------- cases
def cases() -> list[Case]:
    rav4 = str(ROOT / "configs/signal_maps/toyota_rav4_2019.yaml")
    out: list[Case] = []

    def add(
        group: str,
        name: str,
        args: Sequence[str],
        expect: str,
        needle: str = "",
        check: Check | None = None,
        fast: bool = False,
        **kw: object,
    ) -> None:
        out.append(Case(group, name, tuple(args), expect, needle, check, fast, **kw))  # type: ignore[arg-type]

    # --- logs into replay
    replay = ["replay"]
    err_logs = {
        "empty.log": "no CAN frames",
        "blank_lines.log": "no CAN frames",
        "utf16.log": "utf16.log:1",
        "binary.log": "binary.log:1",
        "nul_bytes.log": "nul_bytes.log",
        "bad_byte.log": "bad_byte.log:301",
        "truncated_line.log": "truncated_line.log:301",
        "bad_hex.log": "bad_hex.log:301",
        "id_9_digits.log": "id_9_digits.log:301",
        "fd_70_bytes.log": "fd_70_bytes.log:301",
        "huge_line.log": "huge_line.log:601",
        "extended_ids.log": "none of its 600 frames",
        "stamps_all_inf.log": "timestamp is not a time",
        "car_foreign_only.log": "none of its 800 frames",
        "truncated.log.gz": "truncated.log.gz",
        "random.blf": "random.blf",
        "random.asc": "random.asc",
        "garbage.trc": "garbage.trc",
        "a_directory.log": "is a directory",
        "loop_a.log": "symbolic links",
        "dev_zero.log": "not a regular file",
        "missing.log": "not found",
    }
    fast_logs = {"empty.log", "utf16.log", "bad_hex.log", "loop_a.log"}
    for name, needle in err_logs.items():
        add(
            "log",
            name,
            [*replay, f"IN/logs/{name}", "--out", "OUT/est.log"],
            "error",
            needle,
            fast=name in fast_logs,
        )
    ok_logs = {
        "one_line.log": ("", 1),
        "one_line_no_newline.log": ("", 1),
        "crlf.log": ("1 segment", 1),
        "dlc_12.log": ("wrong_dlc 1", 1),
        "fd_frames.log": ("fd_mismatch", 1),
        "remote_frames.log": ("remote_frame", 1),
        "error_frames.log": ("error_frame 600", 1),
        "same_timestamp.log": ("1 segment", 1),
        "gap_3h.log": ("2 segments (1 gap without output, longest 10800.0 s)", 1),
        "step_back_1s.log": ("2 segments (1 step back)", 1),
        "stamp_inf.log": ("1 frame with a timestamp that is not a time", 1),
        "stamp_nan.log": ("1 frame with a timestamp that is not a time", 1),
        "stamp_1e300.log": ("1 frame with a timestamp that is not a time", 1),
        "stamp_negative.log": ("1 frame with a timestamp that is not a time", 1),
        "non_ascii_channel.log": ("1 segment", 1),
        "long_channel.log": ("1 segment", 1),
        "ünïcødé ✓ name.log": ("1 segment", 1),
        "ok.log.gz": ("1 segment", 1),
    }
    fast_ok = {"gap_3h.log", "non_ascii_channel.log"}
    for name, (also, n) in ok_logs.items():
        add(
            "log",
            name,
            [*replay, f"IN/logs/{name}", "--out", "OUT/est.log"],
            "ok",
            check=out_log("est.log", n, also),
            fast=name in fast_ok,
        )
    add(
        "log",
        "non-ASCII channel, --merge",
        [*replay, "IN/logs/non_ascii_channel.log", "--merge", "--out", "OUT/merged.log"],
        "ok",
        check=out_log("merged.log", 600),
        fast=True,
    )
    add(
        "log",
        "a FIFO nobody writes",
        [*replay, "IN/logs/fifo.log", "--out", "OUT/est.log"],
        "error",
        "no writer",
        timeout_s=30,
    )
    deep = "IN/" + "/".join(["d" * 200] * 19) + "/deep.log"
    add(
        "log",
        "a 3.8 kB path",
        [*replay, deep, "--out", "OUT/est.log"],
        "ok",
        check=out_log("est.log"),
    )

    # --- outputs
    log = "IN/logs/ok.log"
    outs = [
        ("--out /dev/full", ["--out", "/dev/full"], "No space left"),
        ("--csv /dev/full", ["--out", "OUT/est.log", "--csv", "/dev/full"], "No space left"),
        ("--out is the input", ["--out", log], "is the input"),
        ("--out == --csv", ["--out", "OUT/est.log", "--csv", "OUT/est.log"], "give two different"),
        ("--out a directory", ["--out", "OUT/"], "is a directory"),
        ("--out in a missing directory", ["--out", "OUT/no/such/est.log"], "does not exist"),
        ("--out in /proc", ["--out", "/proc/est.log"], "cannot write"),
        ("--out a symlink loop", ["--out", "IN/logs/loop_a.log"], "symbolic links"),
        ("--out a FIFO nobody reads", ["--out", "IN/logs/fifo.log"], "fifo.log"),
        ("--out ''", ["--out", ""], "--out"),
        ("--out a 300-character name", ["--out", "OUT/" + "a" * 300 + ".log"], "too long"),
        ("--max-gap nan", ["--out", "OUT/est.log", "--max-gap", "nan"], "--max-gap"),
        ("--max-gap -1", ["--out", "OUT/est.log", "--max-gap", "-1"], "--max-gap"),
    ]
    fast_out = {"--out a symlink loop", "--out a FIFO nobody reads"}
    for name, args, needle in outs:
        add(
            "output",
            name,
            [*replay, log, *args],
            "error",
            needle,
            fast=name in fast_out,
            timeout_s=30,
        )
    add(
        "output",
        "--out - (standard output)",
        [*replay, log, "--out", "-"],
        "ok",
        check=lambda root, r: (
            None
            if r.stdout.count("#") > 0
            and not (root / "-").exists()
            and not (root / "out" / "-").exists()
            else "no candump lines on stdout"
        ),
        fast=True,
    )
    add(
        "output",
        "--out /dev/null --csv /dev/null",
        [*replay, log, "--out", "/dev/null", "--csv", "/dev/null"],
        "ok",
    )
    add(
        "output",
        "--out with a non-ASCII name",
        [*replay, log, "--out", "OUT/éstimates ✓.log"],
        "ok",
        check=out_log("éstimates ✓.log"),
    )
    long_in = "IN/logs/long.log"
    for signum, label in ((signal.SIGTERM, "SIGTERM"), (signal.SIGINT, "SIGINT")):
        add(
            "signal",
            f"{label} during replay",
            [*replay, long_in, "--out", "OUT/est.log", "--csv", "OUT/est.csv"],
            "signal",
            check=no_file("est.log"),
            signal_after_s=2.5,
            signum=signum,
            timeout_s=40,
        )

    # --- vehicle profiles
    car = ["replay", "IN/logs/car.log", "--out", "OUT/est.log", "--signal-map", rav4]
    ok_profiles = {"no_suffix"}  # a path without .yaml is a path all the same
    fast_profiles = {"mass_nan", "sigma0_1e300", "a_directory"}
    profile_needles = {
        "mass_negative": "mass_kg",
        "mass_zero": "mass_kg",
        "mass_nan": "mass_kg",
        "mass_1e300": "mass_kg",
        "mass_string": "mass_kg",
        "mass_list": "mass_kg",
        "mass_bool": "mass_kg",
        "radius_zero": "wheel_radius_m.fl",
        "radius_negative": "wheel_radius_m.fl",
        "radius_1e9": "wheel_radius_m.fl",
        "radius_scalar": "wheel_radius_m",
        "radius_list": "wheel_radius_m",
        "radius_inf": "wheel_radius_m.fl",
        "inertia_1e30": "wheel_inertia_kg_m2",
        "cg_height_100m": "cg_height_m",
        "wheelbase_1nm": "wheelbase_m",
        "drag_area_1e12": "drag_area_m2",
        "load_share_1": "front_load_share",
        "theta_range_reversed": "theta_range",
        "theta_range_map": "theta_range",
        "theta_range_1e300": "theta_range",
        "driven_axle_middle": "driven_axle",
        "sigma0_1e300": "tyre.sigma0",
        "contact_length_1e10": "tyre.L",
        "mu_s_below_mu_c": "tyre.mu_s",
        "mu_s_1e6": "tyre.mu_s",
        "tyre_list": "tyre",
        "unknown_key": "mass_lb",
        "duplicate_key": "duplicate key 'mass_kg'",
        "name_integer": "name",
        "empty": "expected a mapping",
        "null": "expected a mapping",
        "a_list": "expected a mapping",
        "not_utf8": "not UTF-8",
        "utf16": "not UTF-8",
        "billion_laughs": "billion_laughs.yaml",
        "self_alias": "self_alias.yaml",
        "a_directory": "is a directory",
        "missing.yaml": "not found",
    }
    profile_needles["no_suffix"] = ""
    for name, needle in profile_needles.items():
        arg = f"IN/vehicles/{name}" + (
            "" if name in ("no_suffix", "a_directory") or name.endswith(".yaml") else ".yaml"
        )
        expect = "ok" if name in ok_profiles else "error"
        add(
            "vehicle",
            f"--vehicle {name}",
            [*car, "--vehicle", arg],
            expect,
            needle,
            check=out_log("est.log", 100) if expect == "ok" else None,
            fast=name in fast_profiles,
        )
    add(
        "vehicle",
        "--vehicle no_such_name",
        [*car, "--vehicle", "no_such_name"],
        "error",
        "no_such_name",
    )
    add(
        "vehicle",
        "--vehicle compact_suv (the shipped profile)",
        [*car, "--vehicle", "compact_suv"],
        "ok",
        check=out_log("est.log", 100),
        fast=True,
    )
    add(
        "vehicle",
        "gateway --check-config --vehicle sigma0_1e300",
        [
            "gateway",
            "--check-config",
            "--bus",
            "virtual:x",
            "--signal-map",
            rav4,
            "--vehicle",
            "IN/vehicles/sigma0_1e300.yaml",
        ],
        "error",
        "tyre.sigma0",
    )

    # --- signal maps
    map_needles = {
        "no_message": "accel_x.message",
        "no_signal": "accel_x.signal",
        "dbc_directory": "is a directory",
        "dbc_binary": "binary.dbc",
        "dbc_utf16": "utf16.dbc",
        "dbc_empty": "empty.dbc",
        "dbc_garbage": "garbage.dbc",
        "dbc_no_messages": "no messages",
        "dbc_dev_zero": "not a regular file",
        "dbc_symlink_loop": "symbolic links",
        "dbc_missing": "missing.dbc",
        "dbc_integer": "dbc",
        "dbc_strict_overlap": "overlapping",
        "unit_furlongs": "accel_x.unit",
        "input_list": "accel_x",
        "wheel_speeds_empty": "wheel_speeds",
        "wheel_on_accel_message": "wheel_speeds.fl.signal",
        "vehicle_missing": "no_such_car",
        "duplicate_input": "duplicate key 'accel_x'",
        "gain_nan": "brake_pressure.gain",
        "gain_1e308": "brake_pressure.gain",
        "period_1e300": "vehicle_speed.period_s",
        "period_negative": "vehicle_speed.period_s",
        "range_strings": "vehicle_speed.range[0]",
        "counter_on_float_signal": "vehicle_speed.counter.signal",
        "checksum_md5": "vehicle_speed.checksum.algorithm",
        "gear_ratio_key_1_5": "drive_torque.gear_ratios",
        "force_and_torque": "drive_torque",
        "unknown_key": "wheel_speed_fl",
        "billion_laughs": "billion_laughs.yaml",
    }
    fast_maps = {"no_message", "dbc_directory", "gear_ratio_key_1_5", "period_1e300"}
    base_car = ["replay", "IN/logs/car.log", "--out", "OUT/est.log"]
    for name, needle in map_needles.items():
        add(
            "signal map",
            name,
            [*base_car, "--signal-map", f"IN/maps/{name}.yaml"],
            "error",
            needle,
            fast=name in fast_maps,
        )
    add(
        "signal map",
        "a DBC as the map",
        [*base_car, "--signal-map", str(ROOT / "dbc/vehicles/toyota_nodsu_pt_generated.dbc")],
        "error",
        "invalid YAML",
    )
    add(
        "signal map",
        "a directory as the map",
        [*base_car, "--signal-map", "IN/maps"],
        "error",
        "is a directory",
    )
    add(
        "signal map",
        "ok (hand-written map)",
        [*base_car, "--signal-map", "IN/maps/ok.yaml"],
        "ok",
        check=out_log("est.log", 100),
    )
    add(
        "signal map",
        "gateway --check-config, no message",
        [
            "gateway",
            "--check-config",
            "--bus",
            "virtual:x",
            "--signal-map",
            "IN/maps/no_message.yaml",
        ],
        "error",
        "accel_x.message",
        fast=True,
    )

    # --- gateway configs and flags
    gw = ["gateway", "--check-config", "--bus", "virtual:x"]
    add("config", "--config a log", [*gw, "--config", "IN/logs/ok.log"], "error", "ok.log")
    add("config", "--config a directory", [*gw, "--config", "IN/configs"], "error", "directory")
    add(
        "config",
        "--config billion laughs",
        [*gw, "--config", "IN/configs/billion_laughs.yaml"],
        "error",
        "billion_laughs.yaml",
        fast=True,
    )
    add(
        "config",
        "--config nested 5000 deep",
        [*gw, "--config", "IN/configs/deep.yaml"],
        "error",
        "nested too deeply",
    )
    add(
        "config",
        "inputs.signal_map a list",
        [*gw, "--config", "IN/configs/signal_map_list.yaml"],
        "error",
        "inputs.signal_map",
    )
    add(
        "config",
        "vehicle: a directory",
        [*gw, "--config", "IN/configs/vehicle_directory.yaml"],
        "error",
        "is a directory",
    )
    add(
        "config",
        "loop.rate_hz 1e9",
        [*gw, "--config", "IN/configs/rate_1e9.yaml"],
        "error",
        "loop.rate_hz",
    )
    add(
        "config",
        "gateway --bus nosuch:can0",
        ["gateway", "--check-config", "--bus", "nosuch:can0"],
        "error",
        "nosuch",
    )
    add(
        "config",
        "gateway --duration 1e12",
        ["gateway", "--duration", "1e12"],
        "error",
        "--duration",
    )
    add(
        "config",
        "gateway --duration 1 on a virtual bus, RAV4 map",
        ["gateway", "--bus", "virtual:hostile", "--duration", "1", "--signal-map", rav4],
        "ok",
        check=says("stopped:"),
        timeout_s=30,
    )

    # --- ecu (one wheel and car)
    ecu = ["ecu", "--log", "OUT/ecu.log"]
    add("ecu", "--channel 'a b'", [*ecu, "--channel", "a b"], "error", "--channel", fast=True)
    add("ecu", "--channel ''", [*ecu, "--channel", ""], "error", "--channel")
    add(
        "ecu",
        "--channel vcän0",
        [*ecu, "--channel", "vcän0"],
        "ok",
        check=out_log("ecu.log", 25000),
    )
    add("ecu", "--rate 0", [*ecu, "--rate", "0"], "error", "--rate")
    add(
        "ecu",
        "--scenario a directory",
        [*ecu, "--scenario", "IN/scenarios"],
        "error",
        "is a directory",
    )
    add("ecu", "--scenario a log file", [*ecu, "--scenario", "IN/logs/ok.log"], "error", "ok.log")
    add(
        "ecu",
        "--log is the scenario",
        ["ecu", "--scenario", "IN/car_short.yaml", "--log", "IN/car_short.yaml"],
        "error",
        "is the input",
    )
    add(
        "ecu",
        "car: --rate 100",
        [*ecu, "--scenario", "IN/car_short.yaml", "--rate", "100"],
        "error",
        "--rate",
    )
    add(
        "ecu",
        "car: --vehicle mass_nan",
        [*ecu, "--scenario", "IN/car_short.yaml", "--vehicle", "IN/vehicles/mass_nan.yaml"],
        "error",
        "mass_kg",
    )
    add(
        "ecu",
        "car: the base scenario",
        [*ecu, "--scenario", "IN/car_short.yaml"],
        "ok",
        check=out_log("ecu.log", 1000),
        timeout_s=40,
    )
    scen_needles = {
        "duration_1e9": "duration_s",
        "duration_zero": "duration_s",
        "duration_nan": "duration_s",
        "v0_negative": "v0_m_s",
        "speed_1e6_kmh": "driver[0].speed_kmh",
        "decel_1000": "driver[1].decel_m_s2",
        "decel_negative": "driver[1].decel_m_s2",
        "theta_1e9": "road.theta.start",
        "theta_zero": "road.theta.start",
        "along_space": "road.along",
        "action_fly": "driver[0].action",
        "driver_empty": "driver",
        "seed_float": "seed",
        "vehicle_missing": "no_such_car",
        "unknown_key": "road2",
        "noise_1e9_kmh": "sensors.wheel_speed_noise_kmh",
        "fault_wheel_xx": "faults[0].wheel",
        "fault_reversed": "faults[0].until_s",
        "traffic_missing": "no_such_table",
        "billion_laughs": "billion_laughs.yaml",
    }
    fast_scen = {"duration_1e9", "theta_1e9"}
    for name, needle in scen_needles.items():
        add(
            "scenario",
            name,
            [*ecu, "--scenario", f"IN/scenarios/{name}.yaml"],
            "error",
            needle,
            fast=name in fast_scen,
        )

    # --- score
    add(
        "score",
        "a log without SimTruth",
        ["score", "IN/logs/ok.log"],
        "error",
        "RoadEstimate frames",
        fast=True,
    )
    add("score", "an empty log", ["score", "IN/logs/empty.log"], "error", "no SimTruth")
    add("score", "a UTF-16 log", ["score", "IN/logs/utf16.log"], "error", "utf16.log")
    add(
        "score",
        "--json is the input",
        ["score", "IN/logs/car.log", "--json", "IN/logs/car.log"],
        "error",
        "is the input",
    )
    add(
        "score",
        "--json a directory",
        ["score", "IN/logs/car.log", "--json", "OUT/"],
        "error",
        "is a directory",
    )
    add(
        "score",
        "live: neither --duration nor --idle",
        ["score", "--bus", "virtual:x"],
        "error",
        "--duration",
    )
    add(
        "score",
        "live: --bus nosuch:x",
        ["score", "--bus", "nosuch:x", "--duration", "1"],
        "error",
        "nosuch",
    )

    # --- health
    status = "IN/status/"
    health_cases = {
        "missing.json": "no status file",
        "nan_time.json": "updated_monotonic_s",
        "inf_time.json": "updated_monotonic_s",
        "string_time.json": "updated_monotonic_s",
        "bool_time.json": "updated_monotonic_s",
        "nan_wall.json": "updated_wall_s",
        "not_json.json": "unreadable",
        "future_time.json": "in the future",
        "a_list.json": "not a JSON object",
        "empty.json": "unreadable",
        "state_bogus.json": "state",
        "fifo.json": "not a regular file",
        "a_directory.json": "is a directory",
    }
    for name, needle in health_cases.items():
        add(
            "health",
            name,
            ["health", "--status-file", status + name],
            "unhealthy",
            needle,
            fast=name in ("nan_time.json", "fifo.json"),
        )
    add(
        "health",
        "a fresh running status",
        ["health", "--status-file", status + "fresh.json", "--max-age", "86400"],
        "ok",
        check=says("healthy: running", "stdout"),
    )
    add("health", "--max-age 0", ["health", "--max-age", "0"], "error", "--max-age")

    # --- fleet
    add(
        "fleet",
        "a directory of good and bad logs",
        [
            "fleet",
            "IN/fleet",
            "--out",
            "OUT/fleet",
            "--workers",
            "1",
            "--dashboard",
            ":0",
            "--quiet",
        ],
        "ok",
        check=fleet_rows(
            3,
            [
                "bad_empty.log",
                "bad_utf16.log",
                "bad_random.blf",
                "bad_foreign.log",
                "loop.log",
                "zero.log",
            ],
        ),
        timeout_s=120,
    )
    add(
        "fleet",
        "a glob that matches nothing",
        ["fleet", "IN/nothing*.log", "--out", "OUT/fleet"],
        "error",
        "nothing*.log",
    )
    add(
        "fleet",
        "--workers 0",
        ["fleet", "IN/logs/ok.log", "--out", "OUT/fleet", "--workers", "0"],
        "error",
        "--workers",
    )
    add(
        "fleet",
        "--out is a file",
        ["fleet", "IN/logs/ok.log", "--out", "IN/logs/ok.log"],
        "error",
        "ok.log",
    )
    add(
        "fleet",
        "--vehicle mass_nan",
        ["fleet", "IN/logs/ok.log", "--out", "OUT/fleet", "--vehicle", "IN/vehicles/mass_nan.yaml"],
        "error",
        "mass_kg",
    )

    # --- the other commands
    add("other", "tune --seeds 0", ["tune", "--seeds", "0"], "error", "--seeds")
    add("other", "tune --R nan", ["tune", "--R", "nan"], "error", "--R")
    add(
        "other",
        "tune --out is the scenario",
        ["tune", "--scenario", "IN/paper.yaml", "--out", "IN/paper.yaml", "--R", "0.1"],
        "error",
        "is the input",
    )
    add(
        "other",
        "paper --workers 0",
        ["paper", "--out", "OUT/paper", "--workers", "0"],
        "error",
        "--workers",
    )
    add(
        "other",
        "paper --ki-table a log",
        ["paper", "--out", "OUT/paper", "--quick", "--ki-table", "IN/logs/ok.log"],
        "error",
        "ok.log",
    )
    add(
        "other",
        "paper --out a file",
        ["paper", "--out", "IN/logs/ok.log", "--quick"],
        "error",
        "ok.log",
    )
    add(
        "other",
        "install-systemd --config a directory",
        ["install-systemd", "--root", "OUT/root", "--config", "IN/configs"],
        "error",
        "configs",
    )
    add(
        "other",
        "install-systemd --config a log",
        ["install-systemd", "--root", "OUT/root", "--config", "IN/logs/ok.log"],
        "error",
        "ok.log",
    )
    add(
        "other",
        "demo --scenario a directory",
        ["demo", "--scenario", "IN/scenarios", "--out", "OUT/demo"],
        "error",
        "is a directory",
    )
    add(
        "other",
        "demo --config billion laughs",
        ["demo", "--config", "IN/configs/billion_laughs.yaml", "--out", "OUT/demo"],
        "error",
        "billion_laughs",
    )
    add("other", "no such command", ["frobnicate"], "error", "invalid choice")
    add("other", "no command", [], "error", "")
    return out


def _build_fleet_dir(root: Path) -> None:
    fleet = root / "in" / "fleet"
    logs = root / "in" / "logs"
    fleet.mkdir()
    for name, source in (
        ("good_1.log", "ok.log"),
        ("good_2.log", "gap_3h.log"),
        ("bad_empty.log", "empty.log"),
        ("bad_utf16.log", "utf16.log"),
        ("good_3_vcän0.log", "non_ascii_channel.log"),
        ("bad_random.blf", "random.blf"),
        ("bad_foreign.log", "car_foreign_only.log"),
    ):
        (fleet / name).write_bytes((logs / source).read_bytes())
    os.symlink("loop.log", fleet / "loop.log")
    os.symlink("/dev/zero", fleet / "zero.log")


# ------------------------------------------------------------------------------------ runner
def _resolve(arg: str, root: Path) -> str:
    for prefix, folder in (("IN/", "in"), ("OUT/", "out")):
        if arg.startswith(prefix):
            return str(root / folder / arg[len(prefix) :])
    return arg


def _inputs_named(args: Sequence[str], root: Path) -> list[Path]:
    """The regular input files a case's arguments name (and what a map or config names)."""
    named = []
    for arg in args:
        path = Path(_resolve(arg, root))
        if arg.startswith("IN/") and path.is_file() and not path.is_symlink():
            named.append(path)
    return named


def run_case(case: Case, root: Path) -> Result:
    args = [_resolve(a, root) for a in case.args]
    watched = _inputs_named(case.args, root)
    before = {p: _sha256(p) for p in watched}
    env = dict(os.environ, PYTHONUNBUFFERED="1", COLUMNS="100")
    env.pop("ROADEST_CAN_STATUS_FILE", None)
    started = time.monotonic()
    proc = subprocess.Popen(
        [sys.executable, "-m", "roadest_can", *args],
        cwd=root / "out",
        stdin=subprocess.DEVNULL,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        encoding="utf-8",
        errors="replace",
        env=env,
    )
    try:
        if case.signal_after_s is not None:
            try:
                proc.wait(timeout=case.signal_after_s)
            except subprocess.TimeoutExpired:
                proc.send_signal(case.signum)
        stdout, stderr = proc.communicate(timeout=case.timeout_s)
        returncode: int | None = proc.returncode
    except subprocess.TimeoutExpired:
        proc.kill()
        stdout, stderr = proc.communicate()
        returncode = None
    wall_s = time.monotonic() - started
    changed = [str(p.relative_to(root)) for p in watched if _sha256(p) != before[p]]
    leftovers = [str(p.relative_to(root)) for p in (root / "out").rglob("*.part")]
    result = Result(case, returncode, stdout, stderr, wall_s, changed, leftovers)
    result.problem = judge(result, root)
    return result


def judge(result: Result, root: Path) -> str:
    """Why ``result`` breaks the rule, or "" when it keeps it."""
    case = result.case
    lines = result.lines
    if result.returncode is None:
        return f"no end within {case.timeout_s:g} s"
    if "Traceback" in result.stderr:
        return "traceback"
    if result.changed:
        return f"input changed: {', '.join(result.changed)}"
    if result.leftovers:
        return f"partial output left: {', '.join(result.leftovers)}"
    if case.expect == "error":
        if result.returncode != 2:
            return f"exit {result.returncode}, expected 2"
        if len(lines) != 1:
            return f"{len(lines)} lines on stderr, expected 1"
        if case.needle and case.needle not in lines[0]:
            return f"the line does not name {case.needle!r}"
        return ""
    if case.expect == "unhealthy":
        out = result.stdout.splitlines()
        if result.returncode != 1 or len(out) != 1 or not out[0].startswith("unhealthy:"):
            return f"exit {result.returncode}, stdout {out!r}: expected exit 1, one unhealthy line"
        if result.stderr:
            return "stderr not empty"
        if case.needle and case.needle not in out[0]:
            return f"the line does not name {case.needle!r}"
        return ""
    if case.expect == "signal":
        if result.returncode not in (128 + case.signum, -case.signum, 130):
            return f"exit {result.returncode}, expected {128 + case.signum} (interrupted)"
    elif result.returncode != 0:
        return f"exit {result.returncode}, expected 0"
    if "internal error" in result.stderr or "Warning" in result.stderr:
        return "internal error or warning on stderr"
    if case.check is not None:
        return case.check(root, result) or ""
    return ""


def _cell(text: str, width: int = 150) -> str:
    text = " ".join(text.split())
    if len(text) > width:
        text = text[: width - 3] + "..."
    return text.replace("|", "\\|").replace("`", "'")


def _shown(args: Sequence[str]) -> str:
    shown = []
    for arg in args:
        if len(arg) > 60:
            arg = arg[:28] + "..." + arg[-20:]
        arg = arg.replace(str(ROOT) + "/", "")
        shown.append(arg)
    return shlex.join(["roadest-can", *shown])


def render(results: Sequence[Result], timeout_s: float, wall_s: float) -> str:
    failed = [r for r in results if r.problem]
    groups: dict[str, list[Result]] = {}
    for r in results:
        groups.setdefault(r.case.group, []).append(r)
    lines = [
        "# Hostile inputs: every command, every bad file (issue 13's check)",
        "",
        f"Generated by `{COMMAND}` (scripts/hostile_inputs.py builds each input in a temporary "
        "directory, runs each case as its own process with a timeout and checks the rule).",
        "",
        "The rule: a case ends within its timeout and either fails with exit status 2 and one "
        "line on stderr naming the file, line or key (the `names` column must be in it), or "
        "succeeds with exit 0, no traceback or warning and a correct result (its check); "
        "`health` answers a bad status file with its documented exit 1 and one `unhealthy:` "
        "line; a signal during a replay leaves no file under the output's name. No input "
        "changes (sha256 before and after); no `.part` file is left. `IN/` and `OUT/` are the "
        "case directory's input and output folders.",
        "",
        f"**{len(results)} cases, {len(results) - len(failed)} keep the rule, {len(failed)} "
        f"break it**; timeout {timeout_s:g} s per case (longer for the fleet and signal cases), "
        f"{wall_s:.0f} s in all.",
        "",
        "| group | cases | keep the rule |",
        "|---|---:|---:|",
    ]
    for group, rs in groups.items():
        lines.append(f"| {group} | {len(rs)} | {sum(1 for r in rs if not r.problem)} |")
    lines += [
        "",
        "| # | group | case | command | expected | exit | stderr lines | traceback | inputs "
        "unchanged | s | verdict | first line of stderr (stdout for health) |",
        "|---:|---|---|---|---|---:|---:|---|---|---:|---|---|",
    ]
    for i, r in enumerate(results, 1):
        c = r.case
        expected = {
            "error": "exit 2, 1 line",
            "ok": "exit 0",
            "unhealthy": "exit 1",
            "signal": "interrupted",
        }[c.expect]
        if c.needle:
            expected += f", names `{_cell(c.needle, 40)}`"
        first = r.stdout if c.expect == "unhealthy" or c.group == "health" else r.stderr
        first_line = next((ln for ln in first.splitlines() if ln.strip()), "")
        first_line = first_line.replace(str(ROOT) + "/", "")
        exit_text = "timeout" if r.returncode is None else str(r.returncode)
        verdict = "ok" if not r.problem else f"**FAIL**: {_cell(r.problem, 80)}"
        lines.append(
            f"| {i} | {c.group} | {_cell(c.name, 50)} | `{_cell(_shown(c.args), 110)}` | "
            f"{expected} | {exit_text} | {len(r.lines)} | "
            f"{'yes' if 'Traceback' in r.stderr else 'no'} | "
            f"{'no: ' + ', '.join(r.changed) if r.changed else 'yes'} | {r.wall_s:.1f} | "
            f"{verdict} | {_cell(_strip_root(first_line), 160)} |"
        )
    return "\n".join(lines) + "\n"


_TMP = re.compile(r"/tmp/[^ /]*hostile-[^/ ]*/")


def _strip_root(text: str) -> str:
    return _TMP.sub("", text)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, help="write the markdown table here")
    parser.add_argument("--only", help="run only the cases whose group or name contains this")
    parser.add_argument("--fast", action="store_true", help="only the cases marked fast")
    parser.add_argument("--timeout", type=float, default=DEFAULT_TIMEOUT_S)
    args = parser.parse_args(argv)
    selected = [c for c in cases() if not args.fast or c.fast]
    if args.only:
        selected = [c for c in selected if args.only in c.group or args.only in c.name]
    started = time.monotonic()
    results = []
    with tempfile.TemporaryDirectory(prefix="roadest-hostile-") as tmp:
        root = Path(tmp)
        build_inputs(root)
        everything = _regular_inputs(root / "in")
        for case in selected:
            if not math.isclose(case.timeout_s, DEFAULT_TIMEOUT_S):
                timeout = max(case.timeout_s, args.timeout)
            else:
                timeout = args.timeout
            case = Case(**{**case.__dict__, "timeout_s": timeout})
            result = run_case(case, root)
            results.append(result)
            mark = "ok  " if not result.problem else "FAIL"
            print(f"{mark} {case.group:<10} {case.name:<45} {result.problem}", flush=True)
            for sub in (root / "out").iterdir():  # each case starts with an empty OUT/
                _remove(sub)
        after = _regular_inputs(root / "in")
        changed = sorted(k for k in everything if after.get(k) != everything[k])
        if changed:
            print(f"FAIL inputs changed over the run: {changed}")
    wall_s = time.monotonic() - started
    if args.out is not None:
        args.out.write_text(render(results, args.timeout, wall_s), encoding="utf-8")
        print(f"wrote {args.out}")
    failed = sum(1 for r in results if r.problem)
    print(f"{len(results)} cases, {failed} break the rule")
    return 1 if failed or changed else 0


def _remove(path: Path) -> None:
    if path.is_dir() and not path.is_symlink():
        for sub in path.iterdir():
            _remove(sub)
        path.rmdir()
    else:
        path.unlink()


if __name__ == "__main__":
    sys.exit(main())
