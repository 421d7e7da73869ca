"""The vehicle estimator on the four-wheel virtual ECU's frames (short seeded runs, in process).

``roadest_can.experiments.vehicle_eval`` runs the same VehicleCore and CarScorer as replay +
score. Each test names the failure it guards against (issue 16: the hill-crest false alarm, the
speed estimate locked out after an ABS braking, calibration errors, theta at its range limit).
"""

from __future__ import annotations

import dataclasses
import functools
import json
from typing import Any

import can
import pytest
from car_helpers import car_scenario, compact_suv

from roadest_can.experiments.vehicle_eval import CarEval, car_frames, evaluate
from roadest_can.protocol.status import Status
from roadest_can.vehicle.profile import Wheel
from roadest_can.vehicle.road_class import RoadClass

DRY, ICE = RoadClass.DRY.value, RoadClass.ICE.value


@functools.cache
def _frames(scenario_json: str) -> list[can.Message]:
    return car_frames(car_scenario(**json.loads(scenario_json)), compact_suv())


def run(belief_changes: dict[str, Any] | None = None, **scenario: Any) -> CarEval:
    """The run of ``scenario`` (simulated once per test session) read with ``belief``."""
    belief = dataclasses.replace(compact_suv(), **(belief_changes or {}))
    return evaluate(_frames(json.dumps(scenario, sort_keys=True)), belief)


def ok_classes(result: CarEval) -> list[tuple[float, int, int]]:
    return [(t, got, want) for t, status, got, want in result.trace if status is Status.OK]


#: the front wheels 0.7 % smaller than the rear: 1.4 % of apparent slip before calibration, as
#: in car_cruise_dry's seed (where the crest of its hill gave 0.7 s of ICE with status OK)
CREST = {
    "duration_s": 24.0,
    "seed": 11,
    "v0_m_s": 27.78,
    "sensors": {"radius_error": [-0.007, -0.007, 0.007, 0.007]},
    "road": {
        "along": "distance",
        "theta": {"start": 1.0},
        "grade": {
            "start": 0.0,
            "changes": [
                {"at": 150.0, "to": 5.0, "over": 100.0},
                {"at": 450.0, "to": -3.0, "over": 100.0},
            ],
        },
    },
    "driver": [{"action": "cruise", "for_s": 24.0, "speed_kmh": 100.0}],
}


@pytest.mark.slow
def test_hill_crest_at_100_kmh_is_no_low_friction_claim() -> None:
    result = run(**CREST)
    assert result.score.false_low_friction_s == 0.0
    assert all(got == DRY for _, got, _ in ok_classes(result))
    # the radius ratios calibrate in a 100 km/h cruise (drag: |F| / (m g) 0.035, more than the
    # old coasting limit), with the predicted slip of the driven wheels taken out
    assert result.core is not None
    ratio = result.core.estimator.radius_ratio
    want = (1 - 0.007) / (1 + 0.007)  # k_i = r_i / r_ref: the front wheel's speed is too high
    assert abs(ratio[Wheel.FL] * (1 / want) - 1.0) < 0.0015
    assert abs(ratio[Wheel.FR] * (1 / want) - 1.0) < 0.0015


#: ABS braking on ice, then traction on ice, then dry again
ICE_RUN = {
    "duration_s": 22.0,
    "seed": 12,
    "v0_m_s": 19.44,
    "road": {
        "along": "distance",
        "theta": {
            "start": 1.0,
            "changes": [{"at": 120.0, "to": 8.0, "over": 2.0, "shape": "linear"}],
        },
    },
    "driver": [
        {"action": "cruise", "for_s": 8.0, "speed_kmh": 70.0},
        {"action": "brake", "for_s": 3.0, "decel_m_s2": 4.0},
        {"action": "accelerate", "for_s": 3.0, "accel_m_s2": 2.0},
        {"action": "cruise", "for_s": 8.0, "speed_kmh": 60.0},
    ],
}


@pytest.mark.slow
def test_ice_found_within_seconds_and_speed_not_locked_out_after_abs() -> None:
    result = run(**ICE_RUN)
    score = result.score
    delays = [d for d in score.change_delays_s if d is not None]
    assert delays and delays[0] < 3.0  # the braking on ice tells it within seconds
    # missed 3.15 of 6.18 excited seconds since the excitation hold ends at updates that fit
    # every class alike (docs/estimators.md, "Fresh and sharp evidence only"); under 30 % before
    assert score.missed_low_friction_s < 0.6 * score.low_friction_excited_s
    assert score.within_one_class_ok == 1.0
    # after the ABS braking the reference wheels were beyond the gate and stayed there: the
    # speed then drifted on the accelerometer's bias (v_est 4.4 % RMS on car_ice_patch)
    assert score.v_est_rel_rms < 0.015


#: traction on ice, then off the patch onto dry asphalt while still accelerating: the slip
#: falls from 6 % to 0.4 % at once while the force rises (the end of car_ice_patch, shorter)
ICE_EXIT = {
    "duration_s": 12.0,
    "seed": 13,
    "v0_m_s": 16.667,
    "road": {
        "along": "distance",
        "theta": {
            "start": 8.0,
            "changes": [{"at": 92.0, "to": 1.0, "over": 2.0, "shape": "linear"}],
        },
    },
    "driver": [
        {"action": "cruise", "for_s": 2.0, "speed_kmh": 60.0},
        {"action": "brake", "for_s": 3.0, "decel_m_s2": 4.0},
        {"action": "accelerate", "for_s": 3.0, "accel_m_s2": 2.0},
        {"action": "cruise", "for_s": 4.0, "speed_kmh": 60.0},
    ],
}


def test_leaving_an_ice_patch_is_never_ok_with_ice_on_dry_road() -> None:
    # the slip and force averages lagged the step of the exit by 0.6 s, the grid waited and
    # the excitation hold of the braking on ice kept ICE with status OK on the dry road
    # (0.52 s); now the averages restart at the step and the change-point test withdraws the
    # claim (with compact_suv's theta range to 20 its CUSUM peaks at 1.95 nats here: the
    # change is suspected, from 0.3 nats, not declared; docs/estimators.md)
    result = run(**ICE_EXIT)
    on_ice_ok = [t for t, got, want in ok_classes(result) if want == ICE and got == ICE]
    assert on_ice_ok  # the ABS braking on the ice told ICE
    assert all(abs(got - want) <= 1 for _, got, want in ok_classes(result))
    assert result.score.false_low_friction_s == 0.0
    exit_s = min(t for t, _, _, want in result.trace if t > on_ice_ok[0] and want != ICE)
    assert not [t for t, got, _ in ok_classes(result) if t >= exit_s and got == ICE]


def test_mass_errors_keep_the_class_within_one_step_while_ok() -> None:
    for scale in (0.9, 1.1):
        result = run({"mass_kg": compact_suv().mass_kg * scale}, **ICE_RUN)
        assert all(abs(got - want) <= 1 for _, got, want in ok_classes(result)), scale
        assert result.score.false_low_friction_s < 0.6, scale


def test_theta_beyond_the_profile_range_is_never_ok() -> None:
    # the estimator's theta range stops at 3.0 (snow): the ice of the run lies beyond it; the
    # status must say so (DEGRADED: theta at a range limit), never claim a class with OK
    result = run({"theta_range": (0.8, 3.0)}, **ICE_RUN)
    on_ice = [(s, got) for t, s, got, want in result.trace if want == ICE]
    assert on_ice
    assert not [g for s, g in on_ice if s is Status.OK]
    assert result.degraded_s.get("theta at a range limit", 0.0) > 1.0


def test_the_fdrv_map_reads_the_ecu_drive_force_with_its_checksum() -> None:
    from roadest_can.experiments.vehicle_eval import RAV4_MAP
    from roadest_can.protocol.signal_map import VehicleSignalMap, load_any_signal_map
    from roadest_can.protocol.vehicle_gate import VehicleGate

    smap = load_any_signal_map(RAV4_MAP.with_name("toyota_rav4_2019_fdrv.yaml"))
    assert isinstance(smap, VehicleSignalMap)
    profile = compact_suv()
    gate = VehicleGate(
        smap, {f"wheel_{w.value}": profile.wheel_radius(w) for w in Wheel}.__getitem__
    )
    frames = _frames(
        json.dumps(
            {
                "duration_s": 1.0,
                "driver": [{"action": "accelerate", "for_s": 1.0, "accel_m_s2": 2.0}],
            },
            sort_keys=True,
        )
    )
    forces = []
    for frame in frames:
        sample = gate.process(frame)
        if sample is not None and "drive_force" in sample.values:
            forces.append(sample.values["drive_force"])
    assert len(forces) >= 40  # 50 Hz, none rejected by the checksum
    assert not any(gate.rejections.values())
    # 2 m/s^2 plus drag and rolling on 1735 kg, with the engine's 0.15 s lag at the end
    assert 3000.0 < forces[-1] < 4500.0
