"""A live loop that runs seconds late publishes the thetas replay publishes.

Live, the gateway's ticks are the loop's deadlines; a starved gateway reads its socket late, so at
its ticks the newest input looks stale (SENSOR_TIMEOUT) while frames wait in the queue. The
filter applies every sample at its own time either way; the only thing a tick may decide is the
status. The end of the hold after an outage (CONVERGING, theta of before published) used to be
decided at the tick, and only at a tick that saw fresh inputs: a gateway 2 s behind its bus never
saw one, so after an outage it published the held theta to the end (the vcan canplayer test at
load 10: live 1.668 / 1.706 where replay ended at 1.659 / 1.656). The hold now ends on the
sample that shows the filter converged.
"""

from __future__ import annotations

import can
import pytest

from roadest_can.ecu.traffic import TrafficConfig, generate
from roadest_can.gateway.assembly import build_core
from roadest_can.gateway.config import load_gateway_config
from roadest_can.physics.params import load_vehicle_params
from roadest_can.physics.scenario import load_scenario
from roadest_can.resources import data_root

START_S = 1000.0
PERIOD_S = 0.01  #: the HIL config's loop
INPUT_IDS = (0x100, 0x101)
#: the paper scenario at 100 Hz, an input outage late in it (after its last theta step), after
#: which the filter re-converges before the inputs end
OUTAGE_S = (START_S + 10.0, START_S + 10.4)


@pytest.fixture(scope="module")
def frames() -> list[can.Message]:
    traffic = TrafficConfig(input_rate_hz=100.0, start_time_s=START_S)
    made = generate(load_scenario("paper"), load_vehicle_params(), traffic)
    return [m for m in made if m.arbitration_id in INPUT_IDS
            and not OUTAGE_S[0] <= m.timestamp < OUTAGE_S[1]]  # fmt: skip


def _published(frames: list[can.Message], lag_s: float, keep_every: int) -> list[float]:
    """Theta of each RoadEstimate of a core whose loop reads each frame ``lag_s`` after its
    timestamp and runs only every ``keep_every``-th tick (the others skipped), ticking on for
    3 s after the last input."""
    config = load_gateway_config(data_root() / "configs" / "hil" / "gateway_100hz.yaml")
    core = build_core(config)
    t, i, k, out = frames[0].timestamp, 0, 0, []
    end = frames[-1].timestamp + lag_s + 3.0
    while t < end:
        t += PERIOD_S
        k += 1
        if k % keep_every:
            continue
        while i < len(frames) and frames[i].timestamp <= t - lag_s:
            core.on_frame(frames[i])
            i += 1
        core.tick(t)
        if core.last is not None:
            out.append(core.last.theta)
    return out


def test_a_loop_seconds_late_ends_on_the_replay_theta(frames) -> None:
    replayed = _published(frames, lag_s=0.0, keep_every=1)
    late = _published(frames, lag_s=2.0, keep_every=3)
    # the outage happened and the filter moved while held: the check below can tell
    assert max(replayed) - min(replayed) > 0.4
    assert late[-1] == replayed[-1]
    # and every theta the late loop published is one replay published
    assert set(late) <= set(replayed)
