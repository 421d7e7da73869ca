"""A log's estimates CSV to its row figures: time per status and road class, events, quantiles."""

from __future__ import annotations

import csv
import math

import pytest

from roadest_can.fleet.summary import (
    LowFrictionEvent,
    RoadClass,
    RoadClassThresholds,
    SummaryConfig,
    summarise_csv,
)
from roadest_can.replay import CSV_FIELDS

PERIOD_S = 0.01


def write_csv(path, rows, road_class=None):
    """``rows``: (t_s, theta, mu_max, status); ``road_class``: a column of those values."""
    fields = list(CSV_FIELDS) + (["road_class"] if road_class is not None else [])
    with path.open("w", newline="") as file:
        writer = csv.writer(file)
        writer.writerow(fields)
        for k, (t, theta, mu, status) in enumerate(rows):
            row = [f"{t:.6f}", f"{theta:.6f}", "0.01", f"{mu:.6f}"] + ["0"] * 5 + [status]
            writer.writerow(row + ([road_class[k]] if road_class is not None else []))
    return path


def drive(segments):
    """Rows every 10 ms from ``segments`` of (n rows, mu_max, status)."""
    rows, t = [], 100.0
    for n, mu, status in segments:
        for _ in range(n):
            rows.append((t, 0.9 / mu, mu, status))
            t = round(t + PERIOD_S, 6)
    return rows


def test_seconds_per_status_and_road_class(tmp_path):
    rows = drive([(50, 0.9, "CONVERGING"), (100, 0.9, "OK"), (30, 0.6, "OK"),
                  (40, 0.3, "OK"), (20, 0.1, "SENSOR_TIMEOUT")])  # fmt: skip
    summary = summarise_csv(write_csv(tmp_path / "e.csv", rows), PERIOD_S)
    assert summary.estimates == 240
    assert summary.seconds_by_status["OK"] == pytest.approx(1.7)
    assert summary.seconds_by_status["CONVERGING"] == pytest.approx(0.5)
    assert summary.seconds_by_status["SENSOR_TIMEOUT"] == pytest.approx(0.2)
    by_class = summary.seconds_by_road_class
    assert by_class["dry"] == pytest.approx(1.0)
    assert by_class["wet"] == pytest.approx(0.3)
    assert by_class["snow"] == pytest.approx(0.4)
    assert by_class["ice"] == 0.0  # mu_max 0.1 only while the inputs were stale
    assert by_class["unknown"] == pytest.approx(0.7)
    assert summary.mu_max_min == pytest.approx(0.3)
    assert summary.road_class_source == "mu_max"
    assert summary.events == (
        LowFrictionEvent(101.8, pytest.approx(102.2), RoadClass.SNOW, pytest.approx(0.3)),
    )


def test_event_needs_its_minimum_length_and_takes_the_lowest_class(tmp_path):
    rows = drive([(100, 0.9, "OK"), (10, 0.3, "OK"), (100, 0.9, "OK"),
                  (20, 0.3, "OK"), (10, 0.1, "OK"), (50, 0.9, "OK")])  # fmt: skip
    summary = summarise_csv(write_csv(tmp_path / "e.csv", rows), PERIOD_S)
    (event,) = summary.events  # the 0.1 s stretch is shorter than min_event_s
    assert event.road_class is RoadClass.ICE
    assert event.end_s - event.start_s == pytest.approx(0.3)
    longer = summarise_csv(tmp_path / "e.csv", PERIOD_S, SummaryConfig(min_event_s=0.05))
    assert len(longer.events) == 2


def test_theta_quantiles_over_ok_estimates_only(tmp_path):
    rows = [(100.0 + 0.01 * k, 1.0 + k / 100.0, 0.9, "OK") for k in range(101)]
    rows += [(101.01 + 0.01 * k, 50.0, 0.9, "CONVERGING") for k in range(50)]
    summary = summarise_csv(write_csv(tmp_path / "e.csv", rows), PERIOD_S)
    assert summary.theta_p05 == pytest.approx(1.05)
    assert summary.theta_p50 == pytest.approx(1.5)
    assert summary.theta_p95 == pytest.approx(1.95)


def test_no_ok_estimate_gives_no_quantiles_and_no_events(tmp_path):
    rows = drive([(100, 0.1, "CONVERGING")])
    summary = summarise_csv(write_csv(tmp_path / "e.csv", rows), PERIOD_S)
    assert math.isnan(summary.theta_p50) and math.isnan(summary.mu_max_min)
    assert summary.events == ()
    assert summary.seconds_by_road_class["unknown"] == pytest.approx(1.0)


@pytest.mark.parametrize("values", [("dry", "ice"), ("0", "3"), ("DRY", "ICE")])
def test_road_class_column_wins_over_mu_max(tmp_path, values):
    rows = drive([(50, 0.9, "OK"), (30, 0.9, "OK")])
    classes = [values[0]] * 50 + [values[1]] * 30
    summary = summarise_csv(write_csv(tmp_path / "e.csv", rows, classes), PERIOD_S)
    assert summary.road_class_source == "csv"
    assert summary.seconds_by_road_class["dry"] == pytest.approx(0.5)
    assert summary.seconds_by_road_class["ice"] == pytest.approx(0.3)
    assert [e.road_class for e in summary.events] == [RoadClass.ICE]


def test_thresholds():
    classify = RoadClassThresholds().classify
    assert [classify(m) for m in (1.0, 0.8, 0.79, 0.5, 0.3, 0.25, 0.2, math.nan)] == [
        RoadClass.DRY, RoadClass.DRY, RoadClass.WET, RoadClass.WET, RoadClass.SNOW,
        RoadClass.SNOW, RoadClass.ICE, RoadClass.UNKNOWN,
    ]  # fmt: skip
