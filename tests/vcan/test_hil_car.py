"""HIL, vehicle mode: the four-wheel virtual ECU's traffic, the gateway with the RAV4 map and the
compact SUV profile, and the scorer as processes on vcan0.

The ECU's ``car_hil`` run (10 s on a dry road in the 2019 RAV4's DBC layout: WHEEL_SPEEDS and
KINEMATICS at 100 Hz, BRAKE_MODULE 50 Hz, SPEED 20 Hz, the truth at 50 Hz; a firm acceleration
and a firm brake) is simulated first (``roadest-can ecu --scenario car_hil --log``) and played
in real time by ``canplayer`` (can-utils). The ECU's own real-time mode also simulates first and
then plays; but inside the emulated VM its simulation takes a minute or more of the VM's CPU,
which starves a gateway and a scorer already running (a first version of this test saw the
gateway's loop stall for seconds and the scorer's socket overflow), so the simulation runs
before they start. The gateway runs ``configs/hil/gateway_100hz.yaml`` with
``--signal-map configs/signal_maps/toyota_rav4_2019.yaml --vehicle compact_suv`` (the vehicle
estimator, loop 100 Hz), and ``roadest-can score`` scores the RoadEstimate and RoadCondition
frames against SimTruth and SimTruthCar as it receives them.

The bounds come from rules, not from how fast this machine is:

* the output books balance whatever the load (the rule of ``test_hil_loop``): every RoadEstimate
  deadline is sent or counted skipped, nothing is lost between gateway and scorer;
* a dry road is never reported as a low-friction class with status OK (issue 16), and no class
  is wrong by more than one step while OK;
* ``v_est`` relative RMS below :data:`V_EST_REL_RMS_BOUND`: the issue's 1 % for the estimate
  itself, plus RoadEstimate's quantisation (0.1 m/s: at most 0.05 m/s, 0.5 % of the lowest speed
  of the run, 9.3 m/s), plus the lag the system allows by its own rules, one loop period (10 ms:
  an input is applied at the next tick), one RoadEstimate cycle (10 ms) and a truth period
  (20 ms: the scorer compares with the latest truth; canplayer sends a moment's inputs and truth
  together, so its own lateness moves both), at the run's largest acceleration (5 m/s^2):
  0.2 m/s, 2.2 % at 9.3 m/s.
  Replay of the same frames (no bus, exact timing) gives 0.7 %;
* the drive excites the tyres enough to claim the dry road (replay: OK 4.8 of 10 s): some OK
  time, else the estimator said nothing on a road it can tell.
"""

from __future__ import annotations

import json
import re

import pytest
from hil_helpers import REPO, SCORER_READY, Procs, ecu_log, gateway_config, stats_lines
from vcan_helpers import CHANNEL

pytestmark = pytest.mark.vcan

SCENARIO_S = 10.0  #: s, duration of car_hil
ESTIMATE_PERIOD_S = 0.010  #: s, RoadEstimate cycle of configs/hil/gateway_100hz.yaml
TRUTH_HZ = 50.0  #: SimTruth rate of car_hil
INPUT_HZ = 100.0 + 100.0 + 50.0 + 20.0  #: the map's four messages in car_hil
V_MIN_M_S = 9.3  #: m/s, the lowest speed of car_hil (after the brake)
A_MAX_M_S2 = 5.0  #: m/s^2, its largest acceleration (the brake)
LOOP_PERIOD_S = 0.010  #: s, loop of configs/hil/gateway_100hz.yaml
#: see the module docstring: 1 % + quantisation + the lags the rules allow, at the lowest speed
V_EST_REL_RMS_BOUND = (
    0.01 + 0.05 / V_MIN_M_S
    + A_MAX_M_S2 * (LOOP_PERIOD_S + ESTIMATE_PERIOD_S + 1.0 / TRUTH_HZ) / V_MIN_M_S
)  # fmt: skip
SIGNAL_MAP = REPO / "configs" / "signal_maps" / "toyota_rav4_2019.yaml"


@pytest.fixture
def procs(tmp_path):
    started = Procs(tmp_path)
    yield started
    started.close()


def test_car_ecu_vehicle_gateway_and_scorer_on_vcan(procs, tmp_path, tmp_path_factory):
    log = ecu_log(tmp_path_factory, "--scenario", "car_hil")
    gateway = procs.gateway(
        gateway_config(tmp_path), "gateway", "--signal-map", str(SIGNAL_MAP),
        "--vehicle", "compact_suv",
    )  # fmt: skip
    report = tmp_path / "score.json"
    scorer = procs.roadest(
        "score", "score", "--bus", "socketcan:vcan0", "--idle", "3", "--duration", "300",
        "--json", str(report),
    )  # fmt: skip
    scorer.wait_for(SCORER_READY)
    player = procs.start("canplayer", "canplayer", "-I", str(log), f"{CHANNEL}={CHANNEL}")
    assert player.wait_exit(300) == 0, player.text()
    assert scorer.wait_exit(60) == 0, scorer.text()
    assert gateway.alive(), gateway.text()
    assert gateway.stop() == 0, gateway.text()

    result = json.loads(report.read_text())
    car = result["car"]
    print(f"HIL car: {' | '.join(scorer.text().strip().splitlines()[-2:])}")
    last_line = gateway.text().splitlines()[-1]
    print(f"HIL car: statuses {result['estimate_status']}; gateway: {last_line}")
    # the whole run was seen, and the player kept real time (else the score means nothing)
    assert result["truth_frames"] >= 0.7 * SCENARIO_S * TRUTH_HZ
    assert result["truth_span_s"] >= SCENARIO_S - 0.5
    assert result["truth_span_s"] < 1.25 * SCENARIO_S, (
        f"canplayer took {result['truth_span_s']:.1f} s of wall time for the"
        f" {SCENARIO_S:.0f} s scenario: this machine is too slow or loaded for it"
    )
    # the books (test_hil_loop): RoadEstimates received + cycles counted skipped = the cycles
    # between the first and the last EstimatorStatus, within the gateway's worst lateness
    stopped_stats = stats_lines(gateway.text())[-1]
    late_max_s = float(stopped_stats["late_max"].removesuffix("us")) * 1e-6
    books = result["output_accounting"]
    cycles = books["span_s"] / ESTIMATE_PERIOD_S
    accounted = books["received"] + books["skipped"]
    assert books["span_s"] > SCENARIO_S - 0.5
    assert abs(accounted - cycles) <= late_max_s / ESTIMATE_PERIOD_S + 1, (cycles, books)
    assert result["estimates_lost"] == 0, result
    assert result["bad_frames"] == {}
    # the gateway took the car's frames: the kernel filter kept SimTruth out, no frame failed
    # the gate (the estimator's own chi-square gate on a wheel speed may drop a sample)
    stopped = gateway.text().splitlines()[-1]
    assert "ignored=0" in stopped, stopped
    rejected = re.search(r"rejected=(\S+)", stopped).group(1)
    reasons = {} if rejected == "none" else dict(r.split("=") for r in rejected.split(","))
    assert set(reasons) <= {"innovation"}, stopped
    assert int(stopped_stats["accepted"]) > 0.7 * SCENARIO_S * INPUT_HZ
    # the figures of a car (issue 16), by rule
    assert car["false_low_friction_s"] == 0.0, car
    assert car["ok_s"] > 0.0, car
    assert car["within_one_class_ok"] == 1.0, car
    assert car["v_est_rel_rms"] < V_EST_REL_RMS_BOUND, car
