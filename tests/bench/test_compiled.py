"""The mypyc-compiled hot path is what the build asked for, is current, and gives byte-identical
output to the same sources run interpreted (roadest_can/buildinfo.py)."""

from __future__ import annotations

import csv
import io
import json
import os
import pickle
import subprocess
import sys
from pathlib import Path

import pytest
import yaml

from roadest_can import buildinfo
from roadest_can.canlog import iter_log
from roadest_can.gateway.config import InputsConfig, load_gateway_config
from roadest_can.gateway.core import Estimate, Status
from roadest_can.physics.params import VehicleParams
from roadest_can.protocol.counter import CounterConfig
from roadest_can.protocol.freshness import FreshnessConfig
from roadest_can.replay import ReplayReport, replay
from roadest_can.resources import config_path, data_root

REPO = Path(__file__).resolve().parents[2]


def _expected_compiled() -> int:
    return len(buildinfo.COMPILED_MODULES) if os.environ.get("ROADEST_CAN_COMPILE") != "0" else 0


def test_the_build_is_what_was_asked_for() -> None:
    """``make`` compiles unless ROADEST_CAN_COMPILE=0 (then every module runs interpreted)."""
    compiled = buildinfo.compiled_modules()
    want = os.environ.get("ROADEST_CAN_COMPILE", "auto") != "0"
    wrong = [name for name, flag in compiled.items() if flag is not want]
    assert not wrong, f"{'not ' if want else ''}compiled: {wrong} (run make, or make clean)"


def test_compiled_modules_were_built_from_these_sources() -> None:
    assert buildinfo.stale_extensions() == [], "sources edited after the build: run make"


def _config(tmp_path: Path, kind: str) -> Path:
    mapping = yaml.safe_load(config_path("gateway.yaml").read_text())
    mapping["estimator"]["kind"] = kind
    mapping["vehicle"] = str(config_path("vehicle.yaml"))
    path = tmp_path / f"gateway-{kind}.yaml"
    path.write_text(yaml.safe_dump(mapping))
    return path


@pytest.fixture(scope="module")
def paper_log(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The virtual ECU's paper run with a few bad frames, written by the ECU command."""
    path = tmp_path_factory.mktemp("compiled") / "paper.log"
    subprocess.run(
        [sys.executable, "-m", "roadest_can", "ecu", "--scenario", "paper", "--log", str(path),
         "--seed", "7"],
        cwd=REPO, check=True, timeout=120,
    )  # fmt: skip
    lines = path.read_text().splitlines()
    lines[500] = lines[500][:-2] + ("00" if not lines[500].endswith("00") else "11")  # bad CRC
    del lines[900]  # a lost frame: the counter jumps
    path.write_text("\n".join(lines) + "\n")
    return path


@pytest.mark.parametrize("kind", ["change_ekf", "pi_ekf"])
def test_compiled_replay_equals_the_interpreted_sources(
    kind: str, paper_log: Path, tmp_path: Path
) -> None:
    config = _config(tmp_path, kind)
    reference = buildinfo.interpreted_copy(tmp_path / "pure")
    outputs = {}
    for label, env_path in (("compiled", None), ("interpreted", reference)):
        out, csv = tmp_path / f"{label}.log", tmp_path / f"{label}.csv"
        env = dict(os.environ, ROADEST_CAN_DATA=str(data_root()))
        if env_path is not None:
            env["PYTHONPATH"] = str(env_path)
        cwd = env_path or REPO
        probe = "from roadest_can.buildinfo import *; print(sum(compiled_modules().values()))"
        counted = subprocess.run([sys.executable, "-c", probe], cwd=cwd, env=env, check=True,
                                 capture_output=True, text=True).stdout  # fmt: skip
        assert int(counted) == (0 if env_path is not None else _expected_compiled())
        subprocess.run(
            [sys.executable, "-m", "roadest_can", "replay", str(paper_log), "--out", str(out),
             "--csv", str(csv), "--config", str(config), "--quiet"],
            cwd=cwd, env=env, check=True, timeout=300,
        )  # fmt: skip
        outputs[label] = (out.read_bytes(), csv.read_bytes())
    assert outputs["compiled"][0] == outputs["interpreted"][0]
    assert outputs["compiled"][1] == outputs["interpreted"][1]  # the CSV (6 decimals)
    assert len(outputs["compiled"][1].splitlines()) > 300


@pytest.fixture(scope="module")
def car_log(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The four-wheel virtual ECU's car_hil run (RAV4 layout, 100 Hz inputs, a brake)."""
    path = tmp_path_factory.mktemp("compiled") / "car.log"
    subprocess.run(
        [sys.executable, "-m", "roadest_can", "ecu", "--scenario", "car_hil", "--log", str(path)],
        cwd=REPO, check=True, timeout=300,
    )  # fmt: skip
    return path


def test_compiled_vehicle_replay_equals_the_interpreted_sources(
    car_log: Path, tmp_path: Path
) -> None:
    """The vehicle path (gate, core, estimator) compiled gives the interpreted bytes."""
    reference = buildinfo.interpreted_copy(tmp_path / "pure")
    outputs = {}
    for label, env_path in (("compiled", None), ("interpreted", reference)):
        out, csv_path = tmp_path / f"{label}.log", tmp_path / f"{label}.csv"
        env = dict(os.environ, ROADEST_CAN_DATA=str(data_root()))
        if env_path is not None:
            env["PYTHONPATH"] = str(env_path)
        subprocess.run(
            [sys.executable, "-m", "roadest_can", "replay", str(car_log), "--out", str(out),
             "--csv", str(csv_path), "--signal-map",
             str(REPO / "configs" / "signal_maps" / "toyota_rav4_2019.yaml"),
             "--vehicle", "compact_suv", "--quiet"],
            cwd=env_path or REPO, env=env, check=True, timeout=300,
        )  # fmt: skip
        outputs[label] = (out.read_bytes(), csv_path.read_bytes())
    assert outputs["compiled"] == outputs["interpreted"]
    rows = outputs["compiled"][1].decode().splitlines()
    assert len(rows) > 1000 and "road_class" in rows[0]  # the vehicle core's CSV
    # the estimator got somewhere: the class's confidence and the tyre force move (car_hil's
    # firm brake on dry road uses too little friction to prove DRY, so theta itself is held)
    table = list(csv.DictReader(io.StringIO(outputs["compiled"][1].decode())))
    assert len({r["confidence"] for r in table}) > 50
    assert len({r["tyre_force_n"] for r in table}) > 500


def test_compiled_dataclasses_cross_process_boundaries(paper_log: Path, tmp_path: Path) -> None:
    """Frozen dataclasses of compiled modules pickle through their constructor (pickling.py)."""
    config = load_gateway_config(_config(tmp_path, "change_ekf"))
    report = replay(paper_log, tmp_path / "out.log", config)
    assert isinstance(report, ReplayReport) and isinstance(report.final, Estimate)
    assert report.rejected["crc_mismatch"] == 1  # the fixture's bad frame reached the gate
    assert report.final.status in set(Status)
    values = [
        report,
        report.final,
        VehicleParams(mu_s=0.85),
        InputsConfig(),
        CounterConfig(),
        FreshnessConfig(),
        config,
    ]
    for value in values:
        assert pickle.loads(pickle.dumps(value)) == value, type(value).__name__
    assert sum(1 for _ in iter_log(paper_log)) > 7000


#: run in a child process: every estimator over the simulated paper run, every number of every
#: step (theta, its std, the state and its covariance, the innovation) hashed at full precision
_TRAJECTORY_DIGEST = """
import hashlib, json, sys
from roadest_can.estimators.config import EstimatorConfig, make_estimator
from roadest_can.physics.params import load_vehicle_params
from roadest_can.physics.scenario import load_scenario
from roadest_can.physics.simulator import simulate
p = load_vehicle_params()
sim = simulate(load_scenario("paper"), p, seed=11)
t, u, y = sim.t_s.tolist(), sim.u.tolist(), sim.y.tolist()
out = {"plant": hashlib.sha256(sim.x.tobytes() + sim.y.tobytes()).hexdigest()}
for kind in sys.argv[1:]:
    est = make_estimator(EstimatorConfig.from_mapping({"kind": kind}), p)
    est.reset(t[0], y[0])
    digest = hashlib.sha256()
    for k in range(1, len(t)):
        est.predict(t[k], u[k - 1])
        est.update(t[k], y[k])
        numbers = (est.theta, est.theta_std, est.innovation, *est.x.tolist(), *est.P.ravel())
        digest.update(repr([float(q) for q in numbers]).encode())
    out[kind] = [digest.hexdigest(), repr(est.theta)]
print(json.dumps(out))
"""


def test_compiled_estimators_equal_the_interpreted_sources_bit_for_bit(tmp_path: Path) -> None:
    kinds = ["pi_ekf", "change_ekf", "passivity"]
    reference = buildinfo.interpreted_copy(tmp_path / "pure")
    results = []
    for env_path in (None, reference):
        env = dict(os.environ, ROADEST_CAN_DATA=str(data_root()))
        if env_path is not None:
            env["PYTHONPATH"] = str(env_path)
        run = subprocess.run(
            [sys.executable, "-c", _TRAJECTORY_DIGEST, *kinds], cwd=env_path or REPO, env=env,
            check=True, capture_output=True, text=True, timeout=600,
        )  # fmt: skip
        results.append(json.loads(run.stdout))
    compiled, interpreted = results
    assert compiled == interpreted
    assert set(compiled) == {"plant", *kinds}
