"""Short car scenarios built in code for the four-wheel simulator's tests."""

from __future__ import annotations

import functools
from typing import Any

from roadest_can.carsim.scenario import CarScenario, car_scenario_from_mapping
from roadest_can.vehicle.profile import VehicleProfile, load_vehicle_profile


def car_scenario(**overrides: Any) -> CarScenario:
    """A short car scenario (dry, cruise at 60 km/h for 2 s) with keys replaced."""
    mapping: dict[str, Any] = {
        "kind": "car",
        "description": "test",
        "duration_s": 2.0,
        "seed": 7,
        "v0_m_s": 16.667,
        "road": {"along": "distance", "theta": {"start": 1.0}},
        "driver": [{"action": "cruise", "for_s": 2.0, "speed_kmh": 60.0}],
    }
    mapping.update(overrides)
    return car_scenario_from_mapping(mapping, "test.yaml")


@functools.cache
def compact_suv() -> VehicleProfile:
    """The shipped compact SUV profile, loaded once."""
    return load_vehicle_profile("compact_suv")
