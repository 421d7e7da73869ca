"""Which logs a fleet run takes, and the digests that decide whether an output is current."""

from __future__ import annotations

import dataclasses
import shutil

import pytest
import yaml

from roadest_can.errors import ConfigError
from roadest_can.fleet.digest import config_digest
from roadest_can.fleet.sources import find_logs
from roadest_can.gateway.config import load_gateway_config
from roadest_can.resources import config_path


def test_directories_files_and_globs(tmp_path):
    for name in ("v1/a.log", "v1/2026/b.asc", "v2/c.blf.gz", "v2/notes.txt.bak", "top.trc"):
        (tmp_path / name).parent.mkdir(parents=True, exist_ok=True)
        (tmp_path / name).write_text("x")
    (tmp_path / "other").mkdir()
    (tmp_path / "other/trip.dat").write_text("x")
    found = find_logs([str(tmp_path / "v1"), str(tmp_path / "v2"), str(tmp_path / "*.trc"),
                       str(tmp_path / "other/trip.dat"), str(tmp_path / "v1/a.log")])  # fmt: skip
    by_name = {s.path.name: s.vehicle for s in found}
    assert by_name == {"a.log": "", "b.asc": "2026", "c.blf.gz": "", "top.trc": "",
                       "trip.dat": ""}  # fmt: skip
    whole = {s.path.name: s.vehicle for s in find_logs([str(tmp_path)])}
    assert whole == {"a.log": "v1", "b.asc": "v1", "c.blf.gz": "v2", "top.trc": ""}
    assert [s.path for s in found] == sorted(s.path for s in found)


def test_the_output_directory_is_not_scanned(tmp_path):
    for name in ("v1/a.log", "out/logs/a.log-0123456789/estimates.log", "out/fleet.csv"):
        (tmp_path / name).parent.mkdir(parents=True, exist_ok=True)
        (tmp_path / name).write_text("x")
    found = find_logs([str(tmp_path), str(tmp_path / "out/fleet.csv")], exclude=tmp_path / "out")
    assert [s.path for s in found] == [tmp_path / "v1/a.log"]
    with pytest.raises(ConfigError, match="every log named is under --out"):
        find_logs([str(tmp_path / "out")], exclude=tmp_path / "out")


def test_an_argument_that_names_nothing_is_an_error(tmp_path):
    with pytest.raises(ConfigError, match="no such file, directory or matching glob"):
        find_logs([str(tmp_path / "missing*.log")])
    with pytest.raises(ConfigError, match="directory holds no log"):
        find_logs([str(tmp_path)])


def test_config_digest_follows_the_files_the_config_names(tmp_path):
    default = load_gateway_config()
    assert config_digest(default) == config_digest(load_gateway_config())
    no_state = dataclasses.replace(default, state=dataclasses.replace(default.state, file="x"))
    assert config_digest(no_state) == config_digest(default)  # daemon-only section

    vehicle = tmp_path / "vehicle.yaml"
    shutil.copy(config_path("vehicle.yaml"), vehicle)
    mapping = yaml.safe_load(config_path("gateway.yaml").read_text())
    mapping["vehicle"] = str(vehicle)
    gateway = tmp_path / "gateway.yaml"
    gateway.write_text(yaml.safe_dump(mapping))
    before = config_digest(load_gateway_config(gateway))
    vehicle.write_text(vehicle.read_text().replace("mu_s: 0.9", "mu_s: 0.95"))
    assert config_digest(load_gateway_config(gateway)) != before

    mapping["estimator"]["noise_variance"] = 0.2
    gateway.write_text(yaml.safe_dump(mapping))
    assert config_digest(load_gateway_config(gateway)) != before
