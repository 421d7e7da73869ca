"""The vehicle estimator on a car simulator that is not ours (tools/foreign_car): a short seeded
ice patch replayed through ``roadest-can replay`` with the shipped profile and RAV4 map, scored
from the simulator's own truth. The full check is scripts/foreign_car_check.py."""

from __future__ import annotations

from pathlib import Path

import cantools
import pytest

from foreign_car.bus import RAV4_DBC, ROADEST_DBC, road_class, toyota_checksum
from foreign_car.car import Cycle, Phase
from foreign_car.check import read_estimates, replay, run_case, simulate
from foreign_car.cycles import CYCLES
from foreign_car.tyre import TYRE_SETS
from roadest_can.protocol.checksum import make_checksum
from roadest_can.vehicle import road_class as project_classes

#: dry braking, then 125 m of ice from 150 m: an ABS braking and traction control on it, then
#: a coast that leaves the ice more than the excitation hold (2 s) after the last excitation
#: (a change of road that no excitation shows cannot be seen: docs/vehicle.md), then dry road
ICE_SHORT = Cycle(
    "ice_short", 16.0,
    (Phase("cruise", 17.0, 5.0), Phase("brake", 2.5, 1.5), Phase("cruise", 16.0, 3.0),
     Phase("brake", 3.0, 2.0), Phase("cruise", 14.0, 2.0), Phase("accel", 2.0, 2.5),
     Phase("coast", 0.0, 4.5), Phase("cruise", 15.0, 3.0)),
    road=((0.0, "dry"), (150.0, "ice"), (275.0, "dry")),
)  # fmt: skip


@pytest.mark.parametrize("tyres", sorted(TYRE_SETS))
def test_magic_formula_peak_is_the_road_truth(tyres: str) -> None:
    """max Fx/Fz of each surface is its mu_max, and mu_max maps to the class it is named after
    by the thresholds of roadest_can/vehicle/road_class.py (restated in the simulator)."""
    expected = {"dry": 0, "wet": 1, "snow": 2, "ice": 3}
    for name, surface in TYRE_SETS[tyres].items():
        peak = max(surface.force_coefficient(n * 1e-4, 1.0, 0.0) for n in range(1, 5001))
        assert peak == pytest.approx(surface.mu_max, abs=1e-4)
        assert road_class(surface.mu_max) == expected[name]
        assert project_classes.classify_mu(surface.mu_max).value == expected[name]
    for mu in (0.05, 0.2499, 0.25, 0.4999, 0.5, 0.7999, 0.8, 1.2):
        assert road_class(mu) == project_classes.classify_mu(mu).value


def test_toyota_checksums_agree_with_the_gateway() -> None:
    """The simulator's own checksum of SPEED (the one the RAV4 map checks) is the gateway's."""
    bus = simulate(ICE_SHORT, TYRE_SETS["slope"], seed=3)
    db = cantools.database.load_file(str(RAV4_DBC), strict=False)
    speed = db.get_message_by_name("SPEED")
    check = make_checksum("sum", speed.get_signal_by_name("CHECKSUM"), 8)
    frames = [line.split()[2].split("#") for _, line in bus.lines[:4000]]
    payloads = [bytes.fromhex(d) for i, d in frames if int(i, 16) == speed.frame_id]
    assert len(payloads) > 50
    for data in payloads:
        assert data[7] == check(speed.frame_id, data) == toyota_checksum(speed.frame_id, data, 7)


@pytest.mark.slow
def test_the_estimator_is_honest_on_the_foreign_ice_patch(tmp_path: Path) -> None:
    """Seeded: the ice is found with status OK within 3 s of the first excitation on it and
    kept, and no OK claim is ever two classes off, a low-friction class on dry road, or DRY on
    the ice; the frames pass the gateway's checks (no frame rejected for format or checksum)."""
    result = run_case(ICE_SHORT, TYRE_SETS["slope"], 5, tmp_path, with_project_score=False)
    assert result["true_class_s"]["ICE"] > 5.0  # the drive does reach the ice
    assert result["excited_s"] > 2.0
    assert result["wrong_by_two_ok_s"] == 0.0
    assert result["false_low_ok_s"] == 0.0
    assert result["dry_on_low_ok_s"] == 0.0
    (detect,) = result["detect_s"]
    assert detect is not None and detect <= 3.0
    # ICE claimed with OK for a fifth of the time on the ice at least, not a blip (before the
    # theta range reached mu_max 0.05 the ice rested on its limit and was OK 4.5 of its 9.3 s;
    # 4.7 s with the 2 s excitation hold kept through the frames between two traction-control
    # cycles, 2.6 s now that an update which fits every class alike ends the hold)
    assert result["right_ok_s"] >= 0.2 * result["true_class_s"]["ICE"]
    assert result["v_rel_rms"] < 0.02
    roadest = cantools.database.load_file(str(ROADEST_DBC))
    status = roadest.get_message_by_name("EstimatorStatus")
    last = None
    for line in (tmp_path / "ice_short_est.log").read_text().splitlines():
        ident, data = line.split()[2].split("#")
        if int(ident, 16) == status.frame_id:
            last = status.decode(bytes.fromhex(data))
    assert last is not None
    assert last["rejected_format"] == 0 and last["rejected_e2e"] == 0


@pytest.mark.slow
@pytest.mark.parametrize("tyres", sorted(TYRE_SETS))
def test_ice_is_not_kept_ok_on_the_dry_road_after_the_patch(tyres: str, tmp_path: Path) -> None:
    """Seeded, the check's ``ice_patch`` cycle (traction control across the end of the ice):
    from the first output tick after the front axle reaches the dry road (one tick's frames
    predate it) no estimate is OK with SNOW or ICE. Before the frames of the exit (a transient
    that the grid did not take, then near-zero slip that fits every class) ended the claim, ICE
    was kept with OK 0.36 s (slope) and 0.28 s (table) on the dry road."""
    bus = simulate(CYCLES["ice_patch"], TYRE_SETS[tyres], 1)
    log, out = tmp_path / "ice_patch.log", tmp_path / "ice_patch_est.log"
    bus.write(log)
    replay(log, out)
    on_ice = [s.t_s for s in bus.truth if s.road_class == 3]
    exit_s = next(s.t_s for s in bus.truth if s.t_s > on_ice[-1])
    after = [e for e in read_estimates(out) if exit_s + 0.011 <= e.t_s <= exit_s + 5.0]
    assert len(after) > 400
    assert [e.t_s for e in after if e.status == 0 and e.road_class >= 2] == []
