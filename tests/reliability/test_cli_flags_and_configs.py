"""Flags and configs: a value out of range is one line naming it, exit 2, before anything runs."""

from __future__ import annotations

import argparse
from pathlib import Path

import pytest
from reliability_helpers import assert_one_line_error, digests, run_cli

from roadest_can import argtypes
from roadest_can.cli import plain_text
from roadest_can.errors import ConfigError
from roadest_can.yamlfile import parse_yaml

FLAG_CASES = [
    (["ecu", "--log", "x.log", "--rate", "0"], "argument --rate: must be > 0, got '0'"),
    (["ecu", "--log", "x.log", "--rate", "-5"], "argument --rate: must be > 0"),
    (["ecu", "--log", "x.log", "--rate", "nan"], "argument --rate: must be a finite number"),
    (["ecu", "--log", "x.log", "--rate", "fast"], "argument --rate: expected a number"),
    (["ecu", "--log", "x.log", "--rate", "1e6"], "--rate: must be at most 10000 Hz"),
    (["ecu", "--log", "x.log", "--drop", "1.5"], "argument --drop: must be within 0..1"),
    (["ecu", "--log", "x.log", "--seed", "-1"], "argument --seed: must be within 0..2**63-1"),
    (["ecu", "--log", "x.log", "--start-time", "inf"], "argument --start-time: must be a finite"),
    (
        ["ecu", "--log", "x.log", "--freeze-omega", "5", "2"],
        "--freeze-omega: FROM_S must be before",
    ),
    (["ecu", "--log", "x.log", "--freeze-omega", "50", "60"], "nothing freezes"),
    (
        ["ecu", "--log", "x.log", "--foreign-load", "1e9"],
        "argument --foreign-load: must be at most",
    ),
    (["gateway", "--duration", "0"], "argument --duration: must be > 0"),
    (["gateway", "--duration", "1e12"], "argument --duration: must be > 0 and at most"),
    (["gateway", "--bus", "nosuchiface:can0", "--check-config"], "unknown python-can interface"),
    (["gateway", "--bus", "vcan0", "--check-config"], "expected INTERFACE:CHANNEL"),
    (["replay", "in.log", "--out", "o.log", "--max-gap", "-1"], "argument --max-gap: must be > 0"),
    (["score", "--duration", "-3"], "argument --duration: must be > 0"),
    (["health", "--max-age", "0"], "argument --max-age: must be > 0"),
    (["tune", "--seeds", "0"], "argument --seeds: must be >= 1"),
    (["paper", "--out", "o", "--workers", "0"], "argument --workers: must be >= 1"),
    (["replay"], "the following arguments are required"),
    (["nosuchcommand"], "invalid choice"),
]


@pytest.mark.parametrize(("args", "needle"), FLAG_CASES, ids=[" ".join(a) for a, _ in FLAG_CASES])
def test_bad_flag_is_one_line(tmp_path: Path, args: list[str], needle: str) -> None:
    result = run_cli(args, tmp_path)
    assert_one_line_error(result, "error:", needle)
    assert list(tmp_path.iterdir()) == []  # nothing written


BAD_CONFIGS = {
    "unknown interface": ("bus:\n  interface: nosuchiface\n", "bus.interface: unknown python-can"),
    "empty channel": ("bus:\n  channel: ''\n", "bus.channel: must not be empty"),
    "1e9 is a number": ("loop:\n  rate_hz: 1e9\n", "loop.rate_hz: must be within 1..10000 Hz"),
    "duplicate key": (
        "loop:\n  rate_hz: 100\n  rate_hz: 200\n",
        "line 3: invalid YAML: duplicate key 'rate_hz'",
    ),
    "duplicate section": (
        "loop: {}\nbus: {}\nloop: {}\n",
        "duplicate key 'loop' (first at line 1)",
    ),
    "not utf-8": (b"loop:\n  rate_hz: \xff\xfe\n", "line 2: not UTF-8 text"),
    "tab indent": ("loop:\n\trate_hz: 100\n", "invalid YAML"),
    "a list": ("- 1\n- 2\n", "expected a mapping of sections"),
    "typo": ("loop:\n  rate: 100\n", "loop.rate: unknown key"),
    "bad date": ("vehicle: 2024-02-30\n", "invalid value"),
    "deep nesting": ("[" * 5000, "nested too deeply"),
    "receive mode": ("bus:\n  receive: poll\n", "bus.receive: 'poll' is not one of: loop, thread"),
    "estimator kind": (
        "estimator:\n  kind: ukf\n",
        "estimator.kind: 'ukf' is not one of: change_ekf, pi_ekf, passivity, augmented_ekf, "
        "adaptive_ekf, vehicle_ekf",
    ),
    "vehicle estimator value": (
        "estimator:\n  kind: vehicle_ekf\n  grid_points: 4\n",
        "estimator.grid_points: must be >= 8",
    ),
    "vehicle estimator typo": (
        "estimator:\n  kind: vehicle_ekf\n  K_I: 0.01\n",
        "estimator.K_I: unknown key",
    ),
    "vehicle estimator on one wheel": (
        "estimator:\n  kind: vehicle_ekf\n",
        "estimator.kind: vehicle_ekf needs a vehicle signal map",
    ),
    "estimator flat key": ("estimator:\n  K_I: -1\n", "estimator.K_I: must be > 0"),
    "estimator group": (
        "estimator:\n  change:\n    cusum_threshold: 0\n",
        "estimator.change.cusum_threshold: must be > 0",
    ),
    "inputs typo": ("inputs:\n  freshnes: {}\n", "inputs.freshnes: unknown key"),
}


@pytest.mark.parametrize("case", sorted(BAD_CONFIGS))
def test_bad_config_fails_check_config_and_start(tmp_path: Path, case: str) -> None:
    text, needle = BAD_CONFIGS[case]
    path = tmp_path / "gw.yaml"
    path.write_bytes(text.encode() if isinstance(text, str) else text)
    before = digests(tmp_path)
    # --check-config and the start read the config the same way: both for two cases, to be sure
    starts = [["--check-config"]]
    if case in ("unknown interface", "duplicate key"):
        starts.append(["--duration", "1"])
    for extra in starts:
        result = run_cli(["gateway", "--config", "gw.yaml", *extra], tmp_path)
        assert_one_line_error(result, "roadest-can gateway: error: gw.yaml:", needle)
    assert digests(tmp_path) == before


@pytest.mark.parametrize("target", ["/dev/zero", "directory"])
def test_config_that_is_no_file(tmp_path: Path, target: str) -> None:
    path = tmp_path / "gw.yaml"
    if target == "directory":
        path.mkdir()
    else:
        path.symlink_to(target)
    result = run_cli(["gateway", "--config", "gw.yaml", "--check-config"], tmp_path)
    problem = "is a directory" if target == "directory" else "not a regular file"
    assert_one_line_error(result, "gw.yaml: file:", problem)


def test_scenario_duration_is_bounded(tmp_path: Path) -> None:
    from roadest_can.resources import scenario_path

    text = scenario_path("paper").read_text().replace("duration_s: 12.0", "duration_s: 1e6")
    (tmp_path / "long.yaml").write_text(text)
    result = run_cli(["ecu", "--scenario", "long.yaml", "--log", "out.log"], tmp_path)
    assert_one_line_error(result, "long.yaml: duration_s: must be at most 3600 s")
    assert not (tmp_path / "out.log").exists()


def test_yaml_reads_exponents_as_numbers_and_keeps_merge_keys() -> None:
    data = parse_yaml("a: 1e9\nb: -2.5E-3\nc: 1e\nbase: &b {x: 1}\nd:\n  <<: *b\n  x: 2\n", "t")
    assert data == {"a": 1e9, "b": -2.5e-3, "c": "1e", "base": {"x": 1}, "d": {"x": 2}}
    with pytest.raises(ConfigError, match="t: line 2: invalid YAML: duplicate key 'a'"):
        parse_yaml("a: 1\na: 2\n", "t")


def test_argument_types() -> None:
    assert argtypes.positive_float("2.5") == 2.5
    assert argtypes.fraction("1") == 1.0
    assert argtypes.seed("0x10") == 16
    for fn, text in [(argtypes.positive_float, "0"), (argtypes.fraction, "-0.1"),
                     (argtypes.duration_s, "inf"), (argtypes.timestamp_s, "5e9"),
                     (argtypes.positive_int, "1.5"), (argtypes.nonneg_float, "-1")]:  # fmt: skip
        with pytest.raises(argparse.ArgumentTypeError):
            fn(text)


def test_help_texts_are_plain() -> None:
    assert plain_text("see :class:`~roadest_can.gateway.core.GatewayCore` and ``--out``") == (
        "see GatewayCore and --out"
    )
    result = run_cli(["replay", "--help"], Path.cwd())
    assert result.returncode == 0
    assert "``" not in result.stdout and ":class:" not in result.stdout
    assert "--max-gap" in result.stdout
    score_help = run_cli(["score", "--help"], Path.cwd()).stdout
    assert "SimTruth" in score_help and "--merge" in score_help and "``" not in score_help


def test_devices_as_state_and_status_files_are_not_read_to_their_end(tmp_path: Path) -> None:
    """/dev/zero as the state file or the status file: the gateway starts (without the state) and
    health answers, both promptly (timeouts: a read without end fails the test)."""
    (tmp_path / "gw.yaml").write_text("state:\n  file: /dev/zero\n")
    env = {"ROADEST_CAN_STATUS_FILE": str(tmp_path / "status.json")}
    result = run_cli(["gateway", "--config", "gw.yaml", "--bus", "virtual:zero", "--duration",
                      "0.3"], tmp_path, env=env)  # fmt: skip
    assert result.returncode == 0, result.stderr
    health = run_cli(["health", "--status-file", "/dev/zero"], tmp_path)
    assert health.returncode == 1
    assert health.stdout.startswith("unhealthy: /dev/zero: status file is not a regular file")


def test_state_and_status_files_never_replace_a_device(tmp_path: Path) -> None:
    import os

    from roadest_can.gateway.state_file import save_state
    from roadest_can.systemd.status_file import ServiceState, ServiceStatus, write_status

    fifo = tmp_path / "pipe"
    os.mkfifo(fifo)  # a special file as harmless as /dev/null would not be
    with pytest.raises(ValueError, match="not a regular file"):
        save_state(fifo, {"theta": 1.0}, 0.0)
    with pytest.raises(OSError, match="not a regular file"):
        write_status(fifo, ServiceStatus(ServiceState.RUNNING, 0.0, 0.0, 1))
    assert sorted(p.name for p in tmp_path.iterdir()) == ["pipe"] and not fifo.is_file()
