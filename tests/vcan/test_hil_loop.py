"""HIL: virtual ECU, gateway and scorer as three processes on vcan0, the paper scenario.

The ECU plays ``paper_100hz`` (the paper's scenario with wheel speed and torque at 100 Hz) in real
time, the gateway runs ``configs/hil/gateway_100hz.yaml`` (loop 100 Hz instead of 1 kHz: rates are
lowered because inside the emulated VM Python is 13-50x slower), and ``roadest-can score`` scores
the RoadEstimate frames against the SimTruth frames it receives from the bus.

The ISE bound. The same ECU traffic replayed through the same gateway config (``roadest-can ecu
--scenario paper_100hz --log`` then ``roadest-can replay``, no bus, exact timing) scored 0.25
with the PI-EKF and 0.057 with change_ekf, the default now. Live
on vcan the estimates lag the truth by the gateway's latency and the ticks are not on the
replay's grid: natively that adds little; under TCG the VM run measured 0.062 (change_ekf). The
bound ISE_BOUND = 0.25 is four times that, so a slower emulator does not fail the test,
while a broken link (estimates not following the theta steps: holding theta = 1 scores 2.1,
a gateway that never starts the filter the same) fails it by far.
"""

from __future__ import annotations

import json
import re

import pytest
from hil_helpers import SCORER_READY, Procs, gateway_config, stats_lines

from roadest_vm.pytest_plugin import NOT_REAL_TIME

pytestmark = pytest.mark.vcan

SCENARIO_S = 12.0  #: s, duration of paper_100hz
ESTIMATE_PERIOD_S = 0.010  #: s, RoadEstimate cycle of configs/hil/gateway_100hz.yaml
ISE_BOUND = 0.25  #: s; see the module docstring
#: s, a quarter of the theta range of the scenario (1 .. 1.67) at the end, on snow
FINAL_ERROR_BOUND = 0.17


@pytest.fixture
def procs(tmp_path):
    started = Procs(tmp_path)
    yield started
    started.close()


def test_ecu_gateway_and_scorer_processes_meet_the_ise_bound(procs, tmp_path):
    gateway = procs.gateway(gateway_config(tmp_path))
    report = tmp_path / "score.json"
    scorer = procs.roadest(
        "score", "score", "--bus", "socketcan:vcan0", "--idle", "3", "--duration", "300",
        "--json", str(report),
    )  # fmt: skip
    scorer.wait_for(SCORER_READY)
    # --max-late 0.05: under TCG the player is often descheduled for more than the default 5 ms
    ecu = procs.roadest(
        "ecu", "ecu", "--scenario", "paper_100hz", "--bus", "socketcan:vcan0", "--max-late", "0.05"
    )
    assert ecu.wait_exit(300) == 0, ecu.text()
    assert scorer.wait_exit(60) == 0, scorer.text()
    assert gateway.alive(), gateway.text()
    assert gateway.stop() == 0, gateway.text()

    result = json.loads(report.read_text())
    score = result["score"]
    print(f"HIL loop: {scorer.text().strip().splitlines()[-1]}")
    # The gateway's output rule under load (GatewayCore, OutputSchedule): every RoadEstimate
    # deadline is either sent or, when the loop ran late past it, counted on EstimatorStatus
    # (``overruns``), never lost silently. So, whatever the load, between two EstimatorStatus
    # frames the RoadEstimates received plus the cycles counted skipped make up the cycles of
    # the deadlines between the two; measured by receive times, that is the time between them
    # give or take the difference of their lateness, at most the gateway's worst lateness.
    # A frame the gateway sent but a starved scorer did not read in time (its socket's queue
    # overflowed inside the VM under load) is a gap in the E2E counters: it was sent, so it
    # counts as sent, and the scorer reports it as lost on the way; the gateway's own count of
    # what it sent covers both.
    stopped_stats = stats_lines(gateway.text())[-1]
    late_max_s = float(stopped_stats["late_max"].removesuffix("us")) * 1e-6
    books = result["output_accounting"]
    cycles = books["span_s"] / ESTIMATE_PERIOD_S
    accounted = books["received"] + result["estimates_lost"] + books["skipped"]
    slack = late_max_s / ESTIMATE_PERIOD_S + 1
    assert books["span_s"] > SCENARIO_S
    assert abs(accounted - cycles) <= slack, (cycles, accounted, slack, result)
    assert int(stopped_stats["estimates"]) >= books["received"] + result["estimates_lost"]
    assert result["bad_frames"] == {}
    # the gateway accepted the ECU's frames and rejected none of them, but for the counter jumps
    # that frames the ECU skipped (late, see above) rightly cause
    stopped = gateway.text().splitlines()[-1]
    assert "ignored=0" in stopped, stopped
    rejected = re.search(r"rejected=(\S+)", stopped).group(1)
    reasons = {} if rejected == "none" else dict(r.split("=") for r in rejected.split(","))
    skipped = int(re.search(r"'late_skipped': (\d+)", ecu.text()).group(1))
    # (a run of skipped frames as long as the counter's modulus, 16, reads as a repeated counter)
    assert set(reasons) <= {"counter_jump", "counter_sync", "counter_repeated"}, stopped
    assert not reasons or skipped > 0, (stopped, ecu.text())
    assert result["truth_span_s"] >= 11.5  # the whole 12 s run was seen
    # The ISE says how closely the gateway followed the plant only if the plant ran in real
    # time: the ECU plays on its own clock and skips the frames it is more than --max-late
    # behind on rather than bursting them (with the default 5 ms, under TCG on a loaded host,
    # 16-41 % of them); one that skipped 30 % of its 1,201 truth frames, or took a quarter
    # longer than the scenario, played another experiment (a host that gives the emulated VM
    # too little CPU). The books and the rejections above hold whatever the load.
    truth_share = result["truth_frames"] / 1201
    stretch = result["truth_span_s"] / SCENARIO_S
    if truth_share < 0.7 or stretch >= 1.25:
        pytest.skip(
            f"{NOT_REAL_TIME} the virtual ECU did not run in real time ({truth_share:.0%} of"
            f" its truth frames sent, {result['truth_span_s']:.1f} s of wall time for the"
            f" {SCENARIO_S:.0f} s scenario): this host gave the VM too little CPU to score"
            f" the ISE; books checked"
        )
    assert score["ise_theta"] < ISE_BOUND
    assert score["final_theta_error"] < FINAL_ERROR_BOUND
