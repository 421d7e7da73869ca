"""The car figures of `roadest-can score`: road class, false alarms, missed low friction, delay."""

from __future__ import annotations

import json
import math
from pathlib import Path

import pytest
from car_helpers import car_scenario, compact_suv

from roadest_can.canlog import CandumpWriter, iter_log
from roadest_can.carsim import frames as fr
from roadest_can.carsim.traffic import generate
from roadest_can.cli import main
from roadest_can.protocol.codec import Encoder, decode_frame
from roadest_can.protocol.status import Status
from roadest_can.scoring import CarEstimate, CarScorer, CarTruth
from roadest_can.vehicle.road_class import RoadClass

DRY, WET, SNOW, ICE = (c.value for c in RoadClass)


def test_car_scorer_figures_by_hand() -> None:
    scorer = CarScorer(min_class_s=1.0)
    # truth at 10 Hz: dry 0-2 s, ice 2-4 s (excited 2.5-3.5 s), v = 20 m/s
    for k in range(41):
        t = 0.1 * k
        ice = t >= 2.0 - 1e-9
        scorer.add_truth(t, CarTruth(ICE if ice else DRY, 20.0, ice and 2.5 <= t < 3.5))
    # estimates at 10 Hz: OK dry until 0.5 s, a false ice claim 0.5-0.8 s, low excitation
    # 0.8-2.7 s, then OK snow until 3.0 s and OK ice; v_est 1 % high
    for k in range(41):
        t = 0.1 * k + 0.01
        if t < 0.5:
            est = CarEstimate(True, DRY, 20.2)
        elif t < 0.8:
            est = CarEstimate(True, ICE, 20.2)
        elif t < 2.7:
            est = CarEstimate(False, DRY, 20.2)
        elif t < 3.0:
            est = CarEstimate(True, SNOW, 20.2)
        else:
            est = CarEstimate(True, ICE, 20.2)
        scorer.add_estimate(t, est)
    score = scorer.score()
    assert score.scored_s == pytest.approx(4.0)
    assert score.ok_s == pytest.approx(0.8 + 1.3)
    assert score.false_low_friction_s == pytest.approx(0.3)
    assert score.class_accuracy_ok == pytest.approx((0.5 + 1.0) / 2.1)
    # dry vs ice is 3 classes off, snow vs ice one
    assert score.within_one_class_ok == pytest.approx((0.5 + 0.3 + 1.0) / 2.1)
    assert score.low_friction_excited_s == pytest.approx(1.0)
    assert score.missed_low_friction_s == pytest.approx(0.2)  # 2.5-2.7 s
    assert score.change_delays_s == pytest.approx((1.01,))
    assert score.v_est_rel_rms == pytest.approx(0.01)


def test_a_class_never_found_is_none_and_empty_input_is_nan() -> None:
    scorer = CarScorer()
    for k in range(20):
        scorer.add_truth(0.1 * k, CarTruth(WET if k >= 10 else DRY, 10.0, False))
        scorer.add_estimate(0.1 * k, CarEstimate(True, DRY, 10.0))
    score = scorer.score()
    assert score.change_delays_s == () and score.worst_delay_s is None  # wet for 1 s: no change
    scorer.min_class_s = 0.5
    score = scorer.score()
    assert score.change_delays_s == (None,) and score.worst_delay_s is None
    assert math.isnan(CarScorer().score().class_accuracy_ok)


def test_a_short_transitional_class_is_not_a_change() -> None:
    """Dry -> wet for 0.5 s -> snow: one change, to snow, timed from the start of the snow."""
    scorer = CarScorer()
    for k in range(100):
        t = 0.1 * k
        cls = DRY if t < 3.0 else WET if t < 3.5 else SNOW
        scorer.add_truth(t, CarTruth(cls, 10.0, False))
        scorer.add_estimate(t, CarEstimate(True, SNOW if t >= 4.0 else DRY, 10.0))
    assert scorer.score().change_delays_s == pytest.approx((0.5,))


def test_score_command_on_an_ecu_log_with_estimates(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """A car log with RoadEstimate frames made from its own truth, 0.3 s late, with status OK
    only after 1 s: the score command finds the delay, the accuracy and v_est's error (dry for
    1.5 s, then ice for 2.5 s while braking)."""
    suv = compact_suv()
    scenario = car_scenario(
        duration_s=4.0, road={"along": "time", "theta": {"start": 1.0, "changes": [
            {"at": 1.5, "to": 8.0}]}},
        driver=[{"action": "brake", "for_s": 4.0, "decel_m_s2": 2.0}],
        bus={"foreign_traffic": None},
    )  # fmt: skip
    frames = list(generate(scenario, suv, start_time_s=50.0))
    encoder = Encoder()
    truth = [(m.timestamp, decode_frame(m)[1]) for m in frames
             if m.arbitration_id == fr.SIM_TRUTH_CAR_ID]  # fmt: skip
    estimates = []
    for i in range(len(truth) - 30):  # the class 0.3 s late (100 Hz), v_est 2 % high
        t = truth[i][0] + 0.3
        cls = RoadClass(int(truth[i][1]["road_class"]))
        mu = {RoadClass.DRY: 1.0, RoadClass.ICE: 0.12}[cls]
        status = Status.OK if t >= 51.0 else Status.CONVERGING
        v_est = truth[i + 30][1]["v_fine"] * 1.02
        estimates.append(encoder.road_estimate(t, 1.0 / mu, mu, v_est, 0.0, 0.0, status))
    log = tmp_path / "scored.log"
    with CandumpWriter(log, "vcan0") as out:
        for msg in sorted(frames + estimates, key=lambda m: m.timestamp):
            out.write(msg)
    report_path = tmp_path / "score.json"
    assert main(["score", str(log), "--json", str(report_path)]) == 0
    lines = capsys.readouterr().out.strip().splitlines()
    assert lines[1].startswith("car: road class right")
    car = json.loads(report_path.read_text())["car"]
    assert car["change_delays_s"] == [pytest.approx(0.3, abs=0.011)]
    # OK from 51.0 s to the end of the truth (54.0 s); wrong only in the 0.3 s after the change
    ok_s = car["ok_s"]
    assert ok_s == pytest.approx(3.0, abs=0.03)
    assert car["class_accuracy_ok"] == pytest.approx((ok_s - 0.3) / ok_s, abs=0.01)
    assert car["false_low_friction_s"] == 0.0
    assert 0.015 < car["v_est_rel_rms"] < 0.025  # 2 %, on a 0.1 m/s signal
    assert car["low_friction_excited_s"] > 1.0  # braking on ice: ABS
    assert car["missed_low_friction_s"] == pytest.approx(0.3, abs=0.02)
    assert len([f for f in iter_log(log) if f.arbitration_id == 0x300]) == len(estimates)


def test_road_condition_class_pairs_with_its_estimate() -> None:
    """The vehicle estimator's RoadCondition (0x302) class wins over mu_max's when it was sent
    with the RoadEstimate (same tick); without one the class comes from mu_max."""
    from roadest_can.commands.score import ScoreCollector

    collector = ScoreCollector()
    for k in range(10):
        t = 0.01 * k
        collector.car.add_truth(t, CarTruth(SNOW, 10.0, True))
        collector.car_estimates.append((t + 0.001, True, DRY, 10.0))
        if k >= 5:  # RoadCondition frames from 0.05 s on, 1 ms after their RoadEstimate
            collector.conditions.append((t + 0.002, SNOW))
    collector.car_truth_frames = 10
    score = collector.car_score()
    assert score is not None
    # 0.05-0.09 s right; the last estimate (0.091 s) has no interval after it
    assert score.class_accuracy_ok == pytest.approx(4 / 9)
    assert score.change_delays_s == ()
