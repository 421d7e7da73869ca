"""The car's frames decode with cantools against the real DBC, at the car's rates, seeded."""

from __future__ import annotations

import dataclasses
from collections import Counter

import pytest
from car_helpers import car_scenario, compact_suv

from roadest_can.carsim import frames as fr
from roadest_can.carsim.run import CarRun
from roadest_can.carsim.scenario import Sensors
from roadest_can.carsim.traffic import generate, load_foreign_traffic
from roadest_can.protocol.codec import decode_frame


def _quiet(**overrides: object):  # type: ignore[no-untyped-def]
    return car_scenario(
        sensors={"wheel_speed_noise_kmh": 0.0, "accel_noise_m_s2": 0.0, "accel_bias_m_s2": 0.2,
                 "radius_error": [0.012, -0.008, 0.015, -0.005], "drive_force_error": 0.03},
        **overrides)  # fmt: skip


def test_frames_decode_against_the_car_dbc_within_quantisation() -> None:
    suv = compact_suv()
    run = CarRun(_quiet(driver=[{"action": "accelerate", "for_s": 2.0, "accel_m_s2": 2.0}]), suv)
    frames = fr.CarFrames(run, run.rngs["sensors"])
    db = fr.car_db()
    for _ in range(1500):
        run.advance()
    snap = run.snapshot()
    ws = db.decode_message(fr.WHEEL_SPEEDS_ID, frames.wheel_speeds(snap))
    for i, name in enumerate(("FL", "FR", "RL", "RR")):
        expected = snap.omega_rad_s[i] * suv.wheel_radius_m.fl * 3.6  # the nominal radius
        assert ws[f"WHEEL_SPEED_{name}"] == pytest.approx(expected, abs=0.005 + 1e-9)
        assert ws[f"WHEEL_SPEED_{name}_FAULT"] == 0
    kin_data = frames.kinematics(snap)
    kin = db.decode_message(fr.KINEMATICS_ID, kin_data)
    assert kin["ACCEL_X"] == pytest.approx(snap.accel_m_s2 + 0.2, abs=0.03589 / 2 + 1e-9)
    assert kin_data[-1] == fr.toyota_checksum(fr.KINEMATICS_ID, kin_data)
    speed_data = frames.speed(snap)
    speed = db.decode_message(fr.SPEED_ID, speed_data)
    assert speed["SPEED"] == pytest.approx(sum(ws[f"WHEEL_SPEED_{n}"] for n in
                                               ("FL", "FR", "RL", "RR")) / 4, abs=0.01)  # fmt: skip
    assert speed["CHECKSUM"] == fr.toyota_checksum(fr.SPEED_ID, speed_data)
    eng_data = frames.drive_force(snap)
    eng = db.decode_message(fr.ENG2F41_ID, eng_data)
    assert snap.actuation.drive_force_n > 3000
    assert eng["FDRV"] == pytest.approx(snap.actuation.drive_force_n * 1.03, abs=1.0 + 1e-9)
    assert eng["ENG2F41S"] == fr.toyota_checksum(fr.ENG2F41_ID, eng_data)
    brake = db.decode_message(fr.BRAKE_MODULE_ID, frames.brake_module(snap))
    assert brake["BRAKE_PRESSED"] == 0 and brake["BRAKE_PRESSURE"] == 0


def test_brake_module_and_truth_frames_while_braking() -> None:
    suv = compact_suv()
    run = CarRun(_quiet(driver=[{"action": "brake", "for_s": 2.0, "decel_m_s2": 4.0}]), suv)
    frames = fr.CarFrames(run, run.rngs["sensors"])
    for _ in range(1500):
        run.advance()
    snap = run.snapshot()
    brake = fr.car_db().decode_message(fr.BRAKE_MODULE_ID, frames.brake_module(snap))
    assert brake["BRAKE_PRESSED"] == 1
    assert brake["BRAKE_PRESSURE"] == round(snap.actuation.master_bar) > 20
    for frame_id, builder in ((fr.SIM_TRUTH_CAR_ID, frames.sim_truth_car),
                              (fr.SIM_TRUTH_TYRE_ID, frames.sim_truth_tyre)):  # fmt: skip
        msg = _msg(frame_id, builder(snap))
        name, values = decode_frame(msg)  # checks the E2E CRC
        if name == "SimTruthCar":
            assert values["braking"] == 1 and values["road_class"] == 0  # DRY
            assert values["v_fine"] == pytest.approx(snap.v_m_s, abs=0.0005 + 1e-9)
        else:
            assert values["slip_rl"] == pytest.approx(snap.slip[2], abs=0.001 + 1e-9)
            assert values["mu_used"] == pytest.approx(run.mu_used(snap), abs=0.001 + 1e-9)


def _msg(frame_id: int, data: bytes):  # type: ignore[no-untyped-def]
    import can

    return can.Message(arbitration_id=frame_id, data=data, is_extended_id=False)


def test_rates_and_foreign_traffic() -> None:
    suv = compact_suv()
    scenario = car_scenario(duration_s=2.0)
    counts = Counter(m.arbitration_id for m in generate(scenario, suv))
    assert abs(counts[fr.WHEEL_SPEEDS_ID] - 160) <= 1  # 80 Hz
    assert abs(counts[fr.KINEMATICS_ID] - 160) <= 1
    assert abs(counts[fr.BRAKE_MODULE_ID] - 80) <= 1  # 40 Hz
    assert abs(counts[fr.ENG2F41_ID] - 100) <= 1
    assert abs(counts[fr.SIM_TRUTH_ID] - 200) <= 1
    for msg in load_foreign_traffic("rav4_2019").messages:
        assert abs(counts[msg.id] - 2000.0 / msg.period_ms) <= 1, hex(msg.id)
    no_fdrv = car_scenario(duration_s=0.5, bus={"drive_force": False, "foreign_traffic": None})
    ids = {m.arbitration_id for m in generate(no_fdrv, suv)}
    assert fr.ENG2F41_ID not in ids and 0x025 not in ids and fr.WHEEL_SPEEDS_ID in ids


def test_frames_in_time_order_and_deterministic_with_a_seed() -> None:
    suv = compact_suv()

    def frames(seed: int) -> list[tuple[float, int, bytes]]:
        scenario = car_scenario(duration_s=0.5, seed=seed)
        return [(m.timestamp, m.arbitration_id, bytes(m.data)) for m in generate(scenario, suv)]

    first = frames(3)
    assert first == frames(3)
    assert first != frames(4)
    stamps = [t for t, _, _ in first]
    assert stamps == sorted(stamps)


def test_radius_errors_show_in_free_rolling_wheel_speeds() -> None:
    """The ABS ECU converts with the nominal radius: a free-rolling wheel whose real radius is
    1.5 % larger turns 1.5 % slower and reads 1.5 % low."""
    suv = compact_suv()
    scenario = _quiet(duration_s=1.0)
    run = CarRun(scenario, suv)
    for _ in range(1000):
        run.advance()
    frames = fr.CarFrames(run, run.rngs["sensors"])
    ws = fr.car_db().decode_message(fr.WHEEL_SPEEDS_ID, frames.wheel_speeds(run.snapshot()))
    v_kmh = run.plant.v * 3.6
    assert ws["WHEEL_SPEED_RL"] / v_kmh == pytest.approx(1 / 1.015, abs=2e-4)
    assert ws["WHEEL_SPEED_RR"] / v_kmh == pytest.approx(1 / 0.995, abs=2e-4)
    # unset, the errors are drawn from the seed within +-1 %
    drawn = CarRun(car_scenario(seed=11), suv).radius_error
    assert drawn == CarRun(car_scenario(seed=11), suv).radius_error
    assert all(abs(e) <= 0.01 for e in drawn) and len(set(drawn)) == 4
    assert dataclasses.replace(Sensors(), radius_error=None).radius_error is None


def test_faults_fault_bit_frozen_wheel_stuck_brake_accel_offset_and_drop() -> None:
    suv = compact_suv()
    scenario = _quiet(
        duration_s=1.0,
        driver=[{"action": "brake", "for_s": 1.0, "decel_m_s2": 2.0}],
        bus={"foreign_traffic": None},
        faults=[
            {"kind": "wheel_fault", "wheel": "rl", "from_s": 0.2, "until_s": 0.4},
            {"kind": "wheel_frozen", "wheel": "fr", "from_s": 0.5, "until_s": 0.7},
            {"kind": "brake_stuck", "value": 0, "from_s": 0.5, "until_s": 1.0},
            {"kind": "accel_offset", "value": 8.0, "from_s": 0.6, "until_s": 0.8},
            {"kind": "drop", "message": "KINEMATICS", "from_s": 0.85, "until_s": 0.95},
        ],
    )  # fmt: skip
    db = fr.car_db()
    decoded: dict[int, list[tuple[float, dict]]] = {}
    for msg in generate(scenario, suv):
        if msg.arbitration_id in (fr.WHEEL_SPEEDS_ID, fr.KINEMATICS_ID, fr.BRAKE_MODULE_ID):
            values = db.decode_message(msg.arbitration_id, bytes(msg.data))
            decoded.setdefault(msg.arbitration_id, []).append((msg.timestamp, values))
    wheels = decoded[fr.WHEEL_SPEEDS_ID]
    for t, v in wheels:
        faulty = 0.2 <= t < 0.4
        assert v["WHEEL_SPEED_RL_FAULT"] == int(faulty)
        assert (v["WHEEL_SPEED_RL"] == 0.0) == faulty
    frozen = {v["WHEEL_SPEED_FR"] for t, v in wheels if 0.5 <= t < 0.7}
    assert len(frozen) == 1  # braking: every other sample differs
    assert len({v["WHEEL_SPEED_FL"] for t, v in wheels if 0.5 <= t < 0.7}) > 10
    brake = decoded[fr.BRAKE_MODULE_ID]
    assert all(v["BRAKE_PRESSED"] == 1 for t, v in brake if 0.3 < t < 0.5)
    assert all(v["BRAKE_PRESSED"] == 0 for t, v in brake if t >= 0.5)
    kin = decoded[fr.KINEMATICS_ID]
    assert all(v["ACCEL_X"] > 5.0 for t, v in kin if 0.6 <= t < 0.8)
    assert all(v["ACCEL_X"] < 0.0 for t, v in kin if 0.3 <= t < 0.6)
    assert not [t for t, _ in kin if 0.85 <= t < 0.95]
    assert len([t for t, _ in kin if 0.95 <= t < 1.0]) >= 3


def test_the_accelerometer_reads_the_grade() -> None:
    """Cruising up a 5 % grade (v' = 0), ACCEL_X reads g sin(alpha) plus the bias."""
    import math

    suv = compact_suv()
    scenario = _quiet(duration_s=3.0, road={"theta": {"start": 1.0}, "grade": {"start": 5.0}})
    run = CarRun(scenario, suv)
    for _ in range(5000):
        run.advance()
    snap = run.snapshot()
    assert abs(snap.accel_m_s2) < 0.05
    kin = fr.car_db().decode_message(
        fr.KINEMATICS_ID, fr.CarFrames(run, run.rngs["sensors"]).kinematics(snap)
    )
    expected = 9.81 * math.sin(math.atan(0.05)) + 0.2 + snap.accel_m_s2
    assert kin["ACCEL_X"] == pytest.approx(expected, abs=0.03589 / 2 + 1e-9)
