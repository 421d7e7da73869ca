"""Fixtures of the four-wheel simulator's tests."""

from __future__ import annotations

import pytest

from roadest_can.vehicle.profile import VehicleProfile, load_vehicle_profile


@pytest.fixture(scope="session")
def suv() -> VehicleProfile:
    return load_vehicle_profile("compact_suv")
