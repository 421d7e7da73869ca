"""What scripts/hostile_inputs.py found (docs/results/hostile_inputs.md), each kept as a test.

Every case here once broke issue 13's rule: a traceback or an internal error (exit 1), a run
without end, a wrong result with exit 0, or an error naming the wrong file.
"""

from __future__ import annotations

import argparse
import os
import re
import threading
from pathlib import Path

import pytest
from reliability_helpers import assert_one_line_error, digest, run_cli

from roadest_can.argtypes import log_channel
from roadest_can.canlog import CandumpWriter, iter_log
from roadest_can.carsim.scenario import load_car_scenario
from roadest_can.errors import ConfigError, InputFileError, InvalidInputError, UsageError
from roadest_can.fleet.digest import file_digest
from roadest_can.fleet.sources import find_logs
from roadest_can.frame import Frame
from roadest_can.outfile import AtomicFile, check_outputs
from roadest_can.protocol.dbc import load_dbc
from roadest_can.protocol.signal_map import load_any_signal_map
from roadest_can.resources import data_path, scenario_path
from roadest_can.systemd.status_file import read_status
from roadest_can.vehicle.profile import load_vehicle_profile, vehicle_profile_path

PROFILE = data_path("configs/vehicles/compact_suv.yaml")
CAR_DBC = data_path("dbc/vehicles/toyota_nodsu_pt_generated.dbc")


def _frame(channel: str) -> Frame:
    return Frame(timestamp=1.0, arbitration_id=0x100, data=b"\x01\x02", channel=channel)


# ------------------------------------------------------------------ logs and output files
def test_a_non_ascii_channel_is_written_and_read_back(tmp_path: Path) -> None:
    # was: UnicodeEncodeError (internal error, exit 1) in replay, --merge and the fleet
    path = tmp_path / "out.log"
    with CandumpWriter(path, "vcän0") as out:
        out.write(_frame("vcän0"))
    (frame,) = list(iter_log(path))  # the reader reads the name as ASCII, others replaced
    assert bytes(frame.data) == b"\x01\x02" and frame.channel.startswith("vc")
    again = tmp_path / "again.log"
    with CandumpWriter(again, "vcan0") as out:  # what replay --merge does with it
        out.write(frame)
    assert [bytes(f.data) for f in iter_log(again)] == [b"\x01\x02"]


def test_an_output_that_is_a_symlink_loop_is_refused(tmp_path: Path) -> None:
    # was: RuntimeError "Symlink loop" (internal error, exit 1)
    os.symlink("b.log", tmp_path / "a.log")
    os.symlink("a.log", tmp_path / "b.log")
    with pytest.raises(UsageError, match=r"--out: .*a\.log: .*symlink loop"):
        check_outputs([("--out", tmp_path / "a.log")], [("log", tmp_path / "in.log")])


def test_a_fifo_output_that_nobody_reads_is_refused_at_once(tmp_path: Path) -> None:
    # was: the open for writing waited for a reader for ever
    fifo = tmp_path / "out.fifo"
    os.mkfifo(fifo)
    check_outputs([("--out", fifo)])  # a FIFO is a valid output ...
    with pytest.raises(UsageError, match="out.fifo: a FIFO that no process reads"):
        AtomicFile(fifo)  # ... once something reads it


def test_a_fifo_output_with_a_reader_gets_every_line(tmp_path: Path) -> None:
    fifo = tmp_path / "out.fifo"
    os.mkfifo(fifo)
    got: list[bytes] = []
    fd = os.open(fifo, os.O_RDONLY | os.O_NONBLOCK)  # the reader is there first
    reader = threading.Thread(target=lambda: got.append(_read_all(fd)))
    with AtomicFile(fifo) as out:
        reader.start()
        out.file.write("line\n" * 10_000)  # more than a pipe buffer: the writer waits
    reader.join(timeout=10)
    assert got == [b"line\n" * 10_000]


def _read_all(fd: int) -> bytes:
    os.set_blocking(fd, True)
    with os.fdopen(fd, "rb") as handle:
        return handle.read()


def test_dash_is_the_standard_output(tmp_path: Path, capfd: pytest.CaptureFixture[str]) -> None:
    # was: a file called '-' in the working directory
    with AtomicFile("-") as out:
        out.file.write("(1.000000) vcan0 100#01\n")
    assert capfd.readouterr().out == "(1.000000) vcan0 100#01\n"
    with pytest.raises(UsageError, match="--csv: - is also --out"):
        check_outputs([("--out", "-"), ("--csv", "-")])


def test_replay_to_standard_output(tmp_path: Path, short_log: Path) -> None:
    result = run_cli(["replay", str(short_log), "--out", "-", "--quiet"], tmp_path)
    assert result.returncode == 0, result.stderr
    lines = result.stdout.splitlines()
    assert len(lines) > 100 and all(
        re.match(r"^\(\d+\.\d{6}\) vcan0 [0-9A-F]{3}#", ln) for ln in lines
    )
    assert list(tmp_path.iterdir()) == []


def test_replay_csv_on_a_fifo_nobody_reads_leaves_no_partial_out(
    tmp_path: Path, short_log: Path
) -> None:
    fifo = tmp_path / "est.csv"
    os.mkfifo(fifo)
    before = digest(short_log)
    result = run_cli(["replay", str(short_log), "--out", "est.log", "--csv", str(fifo)], tmp_path)
    assert_one_line_error(result, "est.csv", "no process reads")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["est.csv"]
    assert digest(short_log) == before


@pytest.mark.parametrize("text", ["", "a b", "tab\there", "x" * 65, "new\nline"])
def test_ecu_channel_must_be_a_log_channel(text: str) -> None:
    # was: 'a b' and '' wrote logs that no reader (ours included) can read
    with pytest.raises(argparse.ArgumentTypeError):
        log_channel(text)
    assert log_channel("vcän0") == "vcän0"


# ------------------------------------------------------------------------- health
def _status(tmp_path: Path, mono: str, wall: str = "0", pid: str = "1") -> Path:
    path = tmp_path / "status.json"
    path.write_text(
        f'{{"state": "running", "updated_monotonic_s": {mono}, "updated_wall_s": {wall}, '
        f'"pid": {pid}}}'
    )
    return path


@pytest.mark.parametrize(
    ("mono", "wall", "pid", "key"),
    [
        ("NaN", "0", "1", "updated_monotonic_s"),  # was: "healthy: running, updated nan s ago"
        ("Infinity", "0", "1", "updated_monotonic_s"),
        ('"12.5"', "0", "1", "updated_monotonic_s"),
        ("true", "0", "1", "updated_monotonic_s"),
        ("1.0", "NaN", "1", "updated_wall_s"),
        ("1.0", "0", "1.5", "pid"),
    ],
)
def test_status_file_values_must_be_finite_numbers(
    tmp_path: Path, mono: str, wall: str, pid: str, key: str
) -> None:
    with pytest.raises(InvalidInputError, match=key):
        read_status(_status(tmp_path, mono, wall, pid))


def test_a_status_fifo_is_refused_without_waiting(tmp_path: Path) -> None:
    # was: health waited for a writer for ever
    fifo = tmp_path / "status.json"
    os.mkfifo(fifo)
    with pytest.raises(InvalidInputError, match="not a regular file"):
        read_status(fifo)
    with pytest.raises(InvalidInputError, match="is a directory"):
        read_status(tmp_path)


# -------------------------------------------------------- names and paths of configs
def test_a_path_is_a_path_and_a_name_is_a_name(tmp_path: Path) -> None:
    # was: '--vehicle DIR/x' looked up configs/vehicles/x.yaml, and named that file
    with pytest.raises(ConfigError, match=f"{tmp_path}: vehicle profile: is a directory"):
        vehicle_profile_path(str(tmp_path))
    no_suffix = tmp_path / "car"
    no_suffix.write_text(PROFILE.read_text())
    assert load_vehicle_profile(str(no_suffix)).name == "compact_suv"
    with pytest.raises(ConfigError, match=f"{tmp_path / 'x'}: scenario: file not found"):
        scenario_path(str(tmp_path / "x"))
    assert scenario_path("paper") == data_path("configs/scenarios/paper.yaml")
    with pytest.raises(ConfigError, match="no_such_car.yaml: file: not found"):
        vehicle_profile_path("no_such_car")


def test_a_bare_name_wins_over_a_directory_of_that_name(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    (tmp_path / "paper").mkdir()  # e.g. the output of 'roadest-can paper --out paper'
    monkeypatch.chdir(tmp_path)
    assert scenario_path("paper") == data_path("configs/scenarios/paper.yaml")


def test_dbc_that_is_not_a_file_says_what_it_is(tmp_path: Path) -> None:
    # was: "file: not found" for each of these
    os.symlink("b.dbc", tmp_path / "a.dbc")
    os.symlink("a.dbc", tmp_path / "b.dbc")
    with pytest.raises(ConfigError, match="is a directory"):
        load_dbc(tmp_path)
    with pytest.raises(ConfigError, match="not a regular file"):
        load_dbc("/dev/zero")
    with pytest.raises(ConfigError, match="symbolic links"):
        load_dbc(tmp_path / "a.dbc")


# ---------------------------------------------------------------- figures beyond a car
def _profile(tmp_path: Path, key: str, line: str) -> Path:
    text = re.sub(rf"^(\s*){re.escape(key)}:.*$", lambda m: m.group(1) + line,
                  PROFILE.read_text(), count=1, flags=re.M)  # fmt: skip
    path = tmp_path / "profile.yaml"
    path.write_text(text)
    return path


@pytest.mark.parametrize(
    ("key", "line", "named"),
    [
        ("mass_kg", "mass_kg: 1e300", "mass_kg"),  # was: replayed, exit 0
        ("wheel_radius_m", "wheel_radius_m: {front: 1e9, rear: 1e9}", "wheel_radius_m.fl"),
        ("wheel_inertia_kg_m2", "wheel_inertia_kg_m2: 1e30", "wheel_inertia_kg_m2"),
        ("cg_height_m", "cg_height_m: 100", "cg_height_m"),
        ("wheelbase_m", "wheelbase_m: 1e-9", "wheelbase_m"),
        ("drag_area_m2", "drag_area_m2: 1e12", "drag_area_m2"),
        ("theta_range", "theta_range: [0.8, 1e300]", "theta_range"),  # was: theta_std inf
        ("sigma0", "sigma0: 1e300", "tyre.sigma0"),  # was: overflow warnings, exit 0
        ("L", "L: 1e10", "tyre.L"),  # was: theta 2.8 with status OK
        ("mu_s", "mu_s: 1e6", "tyre.mu_s"),
    ],
)
def test_profile_figures_beyond_any_vehicle_are_refused(
    tmp_path: Path, key: str, line: str, named: str
) -> None:
    with pytest.raises(ConfigError, match=rf"profile\.yaml: {re.escape(named)}: must"):
        load_vehicle_profile(_profile(tmp_path, key, line))


def test_the_shipped_profiles_are_within_the_limits() -> None:
    for path in sorted(data_path("configs/vehicles").glob("*.yaml")):
        load_vehicle_profile(path)


CAR = """\
kind: car
description: hostile base
vehicle: compact_suv
duration_s: 4.0
seed: 1
v0_m_s: 16.0
road: {along: distance, theta: {start: 1.0}}
driver:
  - {action: cruise, for_s: 2.0, speed_kmh: 60.0}
  - {action: brake, for_s: 2.0, decel_m_s2: 4.0}
"""


@pytest.mark.parametrize(
    ("old", "new", "named"),
    [
        ("duration_s: 4.0", "duration_s: 1e9", "duration_s"),  # was: a run without end
        ("speed_kmh: 60.0", "speed_kmh: 1e6", "driver[0].speed_kmh"),
        ("decel_m_s2: 4.0", "decel_m_s2: 1000", "driver[1].decel_m_s2"),
        ("start: 1.0", "start: 1e9", "road.theta.start"),
        ("v0_m_s: 16.0", "v0_m_s: 16.0\nsensors: {wheel_speed_noise_kmh: 1e9}",
         "sensors.wheel_speed_noise_kmh"),
    ],
)  # fmt: skip
def test_car_scenario_figures_beyond_a_car_are_refused(
    tmp_path: Path, old: str, new: str, named: str
) -> None:
    path = tmp_path / "car.yaml"
    path.write_text(CAR.replace(old, new))
    with pytest.raises(ConfigError, match=re.escape(named)):
        load_car_scenario(path)


def _map(tmp_path: Path, extra: str) -> Path:
    path = tmp_path / "map.yaml"
    path.write_text(
        f"dbc: {CAR_DBC}\ndbc_strict: false\nwheel_speeds:\n"
        "  fl: {message: WHEEL_SPEEDS, signal: WHEEL_SPEED_FL, unit: km/h}\n" + extra
    )
    return path


@pytest.mark.parametrize(
    ("extra", "named"),
    [
        # was: gear 1 (int(1.5)), silently
        ("drive_torque: {message: SPEED, signal: SPEED, unit: N m, gear_signal: SPEED, "
         "gear_ratios: {1.5: 2}}\n", "drive_torque.gear_ratios.1.5"),
        ("vehicle_speed: {message: SPEED, signal: SPEED, unit: km/h, period_s: 1e300}\n",
         "vehicle_speed.period_s"),
        ("vehicle_speed: {message: SPEED, signal: SPEED, unit: km/h, period_s: 1e-300}\n",
         "vehicle_speed.period_s"),
        ("brake_pressure: {message: BRAKE_MODULE, signal: BRAKE_PRESSURE, unit: raw, "
         "gain: 1e308}\n", "brake_pressure.gain"),
    ],
)  # fmt: skip
def test_signal_map_numbers_beyond_a_bus_are_refused(
    tmp_path: Path, extra: str, named: str
) -> None:
    with pytest.raises(ConfigError, match=re.escape(named)):
        load_any_signal_map(_map(tmp_path, extra))


def test_gear_values_given_as_digits_still_work(tmp_path: Path) -> None:
    extra = (
        "drive_torque: {message: SPEED, signal: SPEED, unit: N m, gear_signal: SPEED, "
        "gear_ratios: {'1': 12.0, 2: 8.0}}\n"
    )
    smap = load_any_signal_map(_map(tmp_path, extra))
    torque = [i for i in smap.inputs if i.gear_ratios]  # type: ignore[union-attr]
    assert torque[0].gear_ratios == ((1, 12.0), (2, 8.0))


# ----------------------------------------------------------------------------- fleet
def test_a_fleet_directory_scan_reports_what_it_cannot_read(tmp_path: Path) -> None:
    # was: a symlink loop or a device called .log was left out without a word
    (tmp_path / "good.log").write_text("(1.0) vcan0 100#01\n")
    os.symlink("loop.log", tmp_path / "loop.log")
    os.symlink("/dev/zero", tmp_path / "zero.log")
    names = [s.path.name for s in find_logs([str(tmp_path)])]
    assert names == ["good.log", "loop.log", "zero.log"]
    with pytest.raises(InputFileError, match="zero.log: not a regular file"):
        file_digest(tmp_path / "zero.log")  # was: read /dev/zero for ever


def test_fleet_refuses_a_bad_profile_before_any_log(tmp_path: Path, short_log: Path) -> None:
    # was: exit 0, one failed row per log
    bad = _profile(tmp_path, "mass_kg", "mass_kg: .nan")
    result = run_cli(["fleet", str(short_log), "--out", str(tmp_path / "fleet"), "--vehicle",
                      str(bad), "--quiet"], tmp_path)  # fmt: skip
    assert_one_line_error(result, "profile.yaml: mass_kg: must be finite")
    assert not (tmp_path / "fleet").exists()


# ------------------------------------------------------------------ the other commands
def test_tune_refuses_to_overwrite_its_scenario(tmp_path: Path) -> None:
    # was: minutes of tuning, then the scenario overwritten by the K_I table
    scenario = tmp_path / "paper.yaml"
    scenario.write_text(data_path("configs/scenarios/paper.yaml").read_text())
    before = digest(scenario)
    result = run_cli(["tune", "--scenario", str(scenario), "--out", str(scenario), "--R", "0.1"],
                     tmp_path, timeout_s=180)  # fmt: skip
    assert_one_line_error(result, "--out", "is the input --scenario")
    assert digest(scenario) == before


def test_install_systemd_refuses_a_config_the_gateway_cannot_read(
    tmp_path: Path, short_log: Path
) -> None:
    # was: a candump log installed as /etc/roadest-can/gateway.yaml, exit 0
    result = run_cli(["install-systemd", "--root", str(tmp_path / "root"), "--config",
                      str(short_log)], tmp_path)  # fmt: skip
    assert_one_line_error(result, str(short_log), "expected a mapping")
    assert not (tmp_path / "root").exists()


def test_no_command_is_one_line_on_stderr(tmp_path: Path) -> None:
    # was: the whole help on stdout, nothing on stderr
    result = run_cli([], tmp_path, timeout_s=180)  # imports every command
    assert_one_line_error(result, "a command is required", "replay")
    assert result.stdout == ""
