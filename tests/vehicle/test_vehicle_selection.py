"""Selecting vehicle and map: config keys and the --vehicle / --signal-map flags."""

from __future__ import annotations

import logging
from pathlib import Path

import pytest
from rav4_bus import MAP

from roadest_can.cli import main
from roadest_can.gateway.assembly import build_core
from roadest_can.gateway.config import load_gateway_config
from roadest_can.gateway.core import GatewayCore
from roadest_can.gateway.daemon import apply_vehicle_flags
from roadest_can.gateway.vehicle_core import VehicleCore
from roadest_can.resources import data_root

LOG = data_root() / "data" / "rav4_2019" / "2020-02-03-14-31-11_rav4_2019.candump.log"


def test_one_wheel_default_is_the_paper_wheel_and_a_profile_sets_the_radius() -> None:
    default = build_core(load_gateway_config())
    assert isinstance(default, GatewayCore) and default.params.r == 0.25
    suv = build_core(apply_vehicle_flags(load_gateway_config(), "compact_suv", None))
    assert isinstance(suv, GatewayCore) and suv.params.r == pytest.approx(0.353)


def test_vehicle_map_gives_the_vehicle_core() -> None:
    core = build_core(apply_vehicle_flags(load_gateway_config(), None, str(MAP)))
    assert isinstance(core, VehicleCore)
    assert core.profile.name == "compact_suv"  # named by the map
    wheel = build_core(apply_vehicle_flags(load_gateway_config(), "paper_wheel", str(MAP)))
    assert isinstance(wheel, VehicleCore) and wheel.profile.name == "paper_wheel"


def test_cli_flags_and_errors(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    logging.disable(logging.WARNING)
    try:
        out = tmp_path / "out.log"
        rc = main(["replay", str(LOG), "--out", str(out), "--quiet", "--signal-map", str(MAP),
                   "--vehicle", "compact_suv", "--csv", str(tmp_path / "e.csv")])  # fmt: skip
        assert rc == 0 and out.stat().st_size > 0
        header = (tmp_path / "e.csv").read_text().splitlines()[0]
        assert header.endswith(
            "road_class,confidence,theta_age_s,tyre_force_n,slip_driven,nis,degraded"
        )
        rc = main(["replay", str(LOG), "--out", str(out), "--vehicle", "no_such_car",
                   "--signal-map", str(MAP)])  # fmt: skip
        assert rc == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert err[-1].startswith("roadest-can replay: error: ") and "no_such_car" in err[-1]
    finally:
        logging.disable(logging.NOTSET)
