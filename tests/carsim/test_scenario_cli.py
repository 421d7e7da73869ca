"""Car scenarios are typed and validated; `roadest-can ecu` writes a car's candump log."""

from __future__ import annotations

from collections import Counter
from pathlib import Path

import pytest
import yaml
from car_helpers import car_scenario

from roadest_can.canlog import iter_log
from roadest_can.carsim import frames as fr
from roadest_can.carsim.scenario import is_car_scenario, load_car_scenario
from roadest_can.cli import main
from roadest_can.errors import ConfigError
from roadest_can.resources import data_root

SCENARIOS = sorted((data_root() / "configs" / "scenarios").glob("car_*.yaml"))


def test_there_are_car_scenarios_and_they_load() -> None:
    assert len(SCENARIOS) >= 4
    for path in SCENARIOS:
        scenario = load_car_scenario(path)
        assert is_car_scenario(path)
        assert sum(p.for_s for p in scenario.driver) >= scenario.duration_s - 1e-9
        actions = {p.action for p in scenario.driver}
        assert "cruise" in actions and "brake" in actions
    assert not is_car_scenario("paper")


@pytest.mark.parametrize(
    ("change", "key"),
    [
        ({"road": {"theta": {"start": 1.0}, "along": "sideways"}}, "road"),
        ({"driver": [{"action": "fly", "for_s": 1.0}]}, "driver[0]"),
        ({"driver": [{"action": "cruise", "for_s": 1.0}]}, "speed_kmh"),
        ({"driver": [{"action": "brake", "for_s": 1.0, "decel_m_s2": 3, "speed_kmh": 9}]},
         "speed_kmh"),
        ({"sensors": {"radius_error": [0.1, 0, 0, 0]}}, "radius_error"),
        ({"abs": {"release_slip": 0.05, "reapply_slip": 0.1}}, "abs"),
        ({"wheels": 6}, "wheels"),
        ({"road": {"theta": {"start": 1.0, "changes": [{"at": 10, "to": -1}]}}}, "to"),
        ({"road": {"theta": {"start": 1.0}, "grade": {"start": 40.0}}}, "road.grade.start"),
        ({"faults": [{"kind": "drop", "message": "RADAR", "from_s": 0, "until_s": 1}]}, "message"),
        ({"faults": [{"kind": "wheel_fault", "from_s": 0, "until_s": 1}]}, "wheel"),
    ],
)  # fmt: skip
def test_bad_scenarios_name_the_key(change: dict[str, object], key: str) -> None:
    with pytest.raises(ConfigError) as err:
        car_scenario(**change)
    assert key in err.value.item
    assert err.value.source == "test.yaml"


def _write(tmp_path: Path, **change: object) -> Path:
    mapping = yaml.safe_load((data_root() / "configs/scenarios/car_ice_patch.yaml").read_text())
    mapping.update(duration_s=1.0, **change)
    path = tmp_path / "short_car.yaml"
    path.write_text(yaml.safe_dump(mapping))
    return path


def test_cli_log_of_a_car_scenario(tmp_path: Path) -> None:
    scenario = _write(tmp_path)
    out = tmp_path / "car.log"
    assert main(["ecu", "--vehicle", "compact_suv", "--scenario", str(scenario),
                 "--log", str(out), "--channel", "can0", "--start-time", "100"]) == 0  # fmt: skip
    frames = list(iter_log(out))
    counts = Counter(f.arbitration_id for f in frames)
    assert abs(counts[fr.WHEEL_SPEEDS_ID] - 80) <= 1
    assert counts[fr.SIM_TRUTH_CAR_ID] >= 99 and counts[0x025] >= 79
    assert {f.channel for f in frames} == {"can0"}
    assert 100.0 <= frames[0].timestamp < frames[-1].timestamp <= 101.0
    again = tmp_path / "again.log"
    main(["ecu", "--scenario", str(scenario), "--log", str(again), "--channel", "can0",
          "--start-time", "100"])  # fmt: skip
    assert again.read_bytes() == out.read_bytes()
    other = tmp_path / "other.log"
    main(["ecu", "--scenario", str(scenario), "--log", str(other), "--seed", "5"])
    assert other.read_bytes() != out.read_bytes()


@pytest.mark.parametrize(
    ("args", "needle"),
    [
        (["--drop", "0.1"], "--drop"),
        (["--vehicle", "no_such_car"], "no_such_car"),
    ],
)
def test_cli_bad_input_is_one_line_and_status_2(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], args: list[str], needle: str
) -> None:
    scenario = _write(tmp_path)
    status = main(["ecu", "--scenario", str(scenario), "--log", str(tmp_path / "x.log"), *args])
    err = capsys.readouterr().err.strip()
    assert status == 2
    assert len(err.splitlines()) == 1 and needle in err
    assert not (tmp_path / "x.log").exists()


def test_the_one_wheel_loader_refuses_a_car_scenario() -> None:
    from roadest_can.physics.scenario import load_scenario

    with pytest.raises(ConfigError) as err:
        load_scenario("car_ice_patch")
    assert err.value.item == "kind"


def test_cli_never_writes_its_log_over_the_scenario(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    scenario = _write(tmp_path)
    before = scenario.read_bytes()
    assert main(["ecu", "--scenario", str(scenario), "--log", str(scenario)]) == 2
    assert "--log" in capsys.readouterr().err
    assert scenario.read_bytes() == before
