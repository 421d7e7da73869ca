"""Vehicle profiles: typed, validated, and the paper wheel equal to configs/vehicle.yaml."""

from __future__ import annotations

from pathlib import Path

import pytest
import yaml

from roadest_can.errors import ConfigError
from roadest_can.physics.params import load_vehicle_params
from roadest_can.resources import data_root
from roadest_can.vehicle.profile import (
    DrivenAxle,
    Wheel,
    load_vehicle_profile,
)

VEHICLES = data_root() / "configs" / "vehicles"


def test_paper_wheel_is_the_one_wheel_model_exactly() -> None:
    profile = load_vehicle_profile("paper_wheel")
    for wheel in Wheel:
        assert profile.wheel_params(wheel) == load_vehicle_params()


def test_compact_suv_figures() -> None:
    suv = load_vehicle_profile(VEHICLES / "compact_suv.yaml")
    assert suv.driven_axle is DrivenAxle.FRONT
    assert suv.driven_wheels() == (Wheel.FL, Wheel.FR)
    assert suv.wheel_radius(Wheel.RL) == pytest.approx(0.353)
    total_n = sum(suv.static_normal_load_n(w) for w in Wheel)
    assert total_n == pytest.approx(suv.mass_kg * 9.81)
    front_n = suv.static_normal_load_n(Wheel.FL) + suv.static_normal_load_n(Wheel.FR)
    assert front_n / total_n == pytest.approx(0.58)
    # braking (a < 0) moves load to the front axle, total unchanged
    braking = [suv.normal_load_n_at(w, -5.0) for w in Wheel]
    assert braking[0] > suv.static_normal_load_n(Wheel.FL)
    assert sum(braking) == pytest.approx(total_n)
    params = suv.wheel_params(Wheel.FL)
    assert params.Fn == pytest.approx(suv.static_normal_load_n(Wheel.FL))
    assert params.r == pytest.approx(0.353)
    assert 20 < suv.tyre.slip_stiffness < 50


def _write(tmp_path: Path, change: dict[str, object], drop: str | None = None) -> Path:
    mapping = yaml.safe_load((VEHICLES / "compact_suv.yaml").read_text())
    mapping.update(change)
    if drop:
        del mapping[drop]
    path = tmp_path / "car.yaml"
    path.write_text(yaml.safe_dump(mapping))
    return path


@pytest.mark.parametrize(
    ("change", "drop", "key"),
    [
        ({"mass_kg": -1.0}, None, "mass_kg"),
        ({"mass_kg": "heavy"}, None, "mass_kg"),
        ({"masss_kg": 1.0}, None, "masss_kg"),
        ({}, "wheelbase_m", "wheelbase_m"),
        ({"driven_axle": "middle"}, None, "driven_axle"),
        ({"front_load_share": 1.2}, None, "front_load_share"),
        ({"theta_range": [2.0, 1.0]}, None, "theta_range"),
        ({"wheel_radius_m": {"front": 0.3}}, None, "wheel_radius_m"),
        (
            {"wheel_radius_m": {"fl": 0.3, "fr": 0.3, "rl": 0.3, "rr": -0.3}},
            None,
            "wheel_radius_m.rr",
        ),
        ({"tyre": {"sigma0": 1.0}}, None, "tyre"),
    ],
)
def test_bad_profile_names_file_and_key(
    tmp_path: Path, change: dict[str, object], drop: str | None, key: str
) -> None:
    path = _write(tmp_path, change, drop)
    with pytest.raises(ConfigError) as info:
        load_vehicle_profile(path)
    assert info.value.source == str(path)
    assert info.value.item.startswith(key)


def test_per_wheel_radii(tmp_path: Path) -> None:
    radii = {"fl": 0.350, "fr": 0.351, "rl": 0.352, "rr": 0.353}
    profile = load_vehicle_profile(_write(tmp_path, {"wheel_radius_m": radii}))
    assert [profile.wheel_radius(w) for w in Wheel] == pytest.approx(list(radii.values()))


def test_missing_profile_is_a_config_error(tmp_path: Path) -> None:
    with pytest.raises(ConfigError):
        load_vehicle_profile(tmp_path / "none.yaml")
    with pytest.raises(ConfigError):
        load_vehicle_profile("no_such_car")
