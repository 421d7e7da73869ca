"""HIL faults on vcan0: the link going down and up, a flood of foreign frames, ``kill -9``.

Input traffic is a ``roadest-can ecu --scenario paper_100hz --log`` log played by ``canplayer``
(C, so it keeps real time even in the emulated VM); the gateway runs
``configs/hil/gateway_100hz.yaml`` (loop lowered to 100 Hz for the VM, state saved every 1 s).
Nothing here is timed: inside the VM these assert survival, reporting and recovery.
Malformed and wrong-CRC frames are in ``test_hil_canplayer.py`` (they share its run).
"""

from __future__ import annotations

import json
import re
import subprocess
import time
from pathlib import Path

import can
import pytest
from hil_helpers import (
    Procs,
    ecu_log,
    gateway_config,
    read_status_file,
    split_log,
    stats_lines,
    wait_settled,
    wait_until,
)
from vcan_helpers import CHANNEL, ip_link

from roadest_can.protocol.codec import decode_frame
from roadest_can.protocol.status import Status

pytestmark = pytest.mark.vcan

RESTORED = re.compile(r"restored theta=(?P<theta>[0-9.]+) from (?P<path>\S+)")


@pytest.fixture
def procs(tmp_path):
    started = Procs(tmp_path)
    yield started
    started.close()


@pytest.fixture
def paper_log(tmp_path_factory) -> Path:
    return ecu_log(tmp_path_factory, "--scenario", "paper_100hz")


def estimates(bus: can.BusABC, n: int, timeout_s: float = 60.0) -> list[dict]:
    """The next ``n`` RoadEstimate signal dicts received on ``bus``."""
    out: list[dict] = []
    deadline = time.monotonic() + timeout_s
    while len(out) < n:
        if time.monotonic() > deadline:
            pytest.fail(f"only {len(out)} of {n} RoadEstimate frames within {timeout_s:.0f} s")
        msg = bus.recv(timeout=1.0)
        if msg is not None and msg.arbitration_id == 0x300:
            out.append(decode_frame(msg)[1])
    return out


def running_estimate(bus: can.BusABC, timeout_s: float = 60.0) -> dict:
    """The first RoadEstimate whose status says the filter is running on fresh inputs."""
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        for values in estimates(bus, 1, timeout_s):
            if values["status"] not in (Status.SENSOR_TIMEOUT, Status.DEGRADED, Status.FAULT):
                return values
    pytest.fail(f"no RoadEstimate with fresh inputs within {timeout_s:.0f} s")


def estimate_bus() -> can.BusABC:
    filters = [{"can_id": 0x300, "can_mask": 0x7FF, "extended": False}]
    return can.Bus(interface="socketcan", channel=CHANNEL, can_filters=filters)


def test_link_down_and_up_mid_run_is_reported_and_recovered(procs, tmp_path, paper_log, vcan0):
    first, second = tmp_path / "first.log", tmp_path / "second.log"
    split_log(paper_log, 5.0, first, second)
    config = gateway_config(tmp_path)
    gateway = procs.gateway(config)
    player = procs.start("canplayer-1", "canplayer", "-I", str(first), f"{vcan0}={vcan0}")
    assert player.wait_exit(60) == 0, player.text()

    ip_link("set", vcan0, "down")
    status_file = tmp_path / "status.json"
    down = wait_until(
        lambda: (s := read_status_file(status_file)) and "bus=DOWN" in s["detail"] and s,
        "the status file to report bus=DOWN",
    )
    time.sleep(1.0)  # down for a while: the bus thread retries with backoff
    ip_link("set", vcan0, "up")

    listener = estimate_bus()
    try:
        estimates(listener, 1)  # the gateway sends again
        flush(listener)
        player = procs.start("canplayer-2", "canplayer", "-I", str(second), f"{vcan0}={vcan0}")
        resumed = running_estimate(listener)
        assert player.wait_exit(60) == 0, player.text()
    finally:
        listener.shutdown()
    assert gateway.alive(), gateway.text()
    assert gateway.stop() == 0, gateway.text()

    log = gateway.text()
    print(f"HIL link down: status file said {down['detail']!r}; resumed with {resumed}")
    # reported in the log: by the receive, or by the send that the kernel told first
    assert re.search(r"CAN (receive|send) failed .*reopening the bus", log), log[-3000:]
    final = stats_lines(log)[-1]
    assert final["bus"] == "up"
    assert int(final["reopens"]) >= 1  # the bus thread reopened the socket
    assert 1.1 < resumed["theta"] < 2.0  # resumed from where it was (a fresh start is at 1.0)


def test_foreign_flood_is_kept_out_by_the_kernel_filter(procs, tmp_path, paper_log, vcan0):
    config = gateway_config(tmp_path)
    gateway = procs.gateway(config)
    before, drops_before = link_packets(vcan0), link_drops(vcan0)
    # full rate (-g 0), random extended ids, random length and data; -i: ignore ENOBUFS
    flood = procs.start("cangen", "cangen", "-g", "0", "-e", "-I", "r", "-L", "r", "-D", "r",
                        "-i", vcan0)  # fmt: skip
    listener = estimate_bus()
    try:
        player = procs.start("canplayer", "canplayer", "-I", str(paper_log), f"{vcan0}={vcan0}")
        assert player.wait_exit(120) == 0, player.text()
        flood.stop()
        wait_settled(tmp_path / "status.json")  # a starved gateway may still be catching up
        flush(listener)
        after = estimates(listener, 5)  # inputs stopped: the last estimate is held and sent
    finally:
        listener.shutdown()
    flooded = link_packets(vcan0) - before
    dropped = link_drops(vcan0) - drops_before
    assert gateway.alive(), gateway.text()
    assert gateway.stop() == 0, gateway.text()

    final = stats_lines(gateway.text())[-1]
    played_inputs = sum(1 for line in paper_log.read_text().splitlines()
                        if " 100#" in line or " 101#" in line)  # fmt: skip
    rejected = {} if final["rejected"] == "none" else dict(
        r.split("=") for r in final["rejected"].split(",")
    )  # fmt: skip
    print(f"HIL flood: {flooded} frames on {vcan0} during the run ({played_inputs} inputs,"
          f" kernel rx drops {dropped});"
          f" gateway rx={final['rx']} accepted={final['accepted']} ignored={final['ignored']}"
          f" rejected={final['rejected']} overflow={final['overflow']}"
          f" rx_dropped={final['rx_dropped']}"
          f" overruns={final['overruns']}")  # fmt: skip
    assert flooded > 10 * played_inputs  # it was a flood
    assert final["ignored"] == "0"  # not one foreign frame reached the gateway's socket
    assert final["overflow"] == "0"
    # the books: every frame received was an input, accepted or rejected
    rx, accepted = int(final["rx"]), int(final["accepted"])
    assert rx == accepted + sum(int(n) for n in rejected.values()), final
    # Under a full-rate flood the kernel's input backlog overflows and drops frames of any
    # sender (counted on the link), and a starved gateway's socket queue may overflow too
    # (counted by the kernel: ``rx_dropped``). So the inputs it missed are at most those drops,
    # and its only rejections are the E2E counter's verdicts on the gaps they left: per gap,
    # one frame whose counter jumped and ``sync_frames`` (1) before the sequence is trusted.
    missed = played_inputs - rx
    socket_dropped = int(final["rx_dropped"])
    assert 0 <= missed <= dropped + socket_dropped, (missed, dropped, final)
    assert set(rejected) <= {"counter_jump", "counter_sync"}, final
    assert sum(int(n) for n in rejected.values()) <= 2 * missed, (missed, final)
    assert all(1.2 < e["theta"] < 2.0 for e in after)  # it estimated through to snow (1.67)


def link_stats(channel: str) -> dict:
    done = subprocess.run(
        ["ip", "-s", "-j", "link", "show", channel], capture_output=True, text=True, check=True
    )
    return json.loads(done.stdout)[0]["stats64"]


def link_packets(channel: str) -> int:
    """Frames the kernel counted on ``channel`` (tx of every sender)."""
    return int(link_stats(channel)["tx"]["packets"])


def link_drops(channel: str) -> int:
    return int(link_stats(channel)["rx"]["dropped"])


def flush(bus: can.BusABC) -> None:
    """Discard what is queued on ``bus`` (its receive buffer may hold old frames)."""
    while bus.recv(timeout=0.0) is not None:
        pass


def test_kill_9_and_restart_from_the_state_file(procs, tmp_path, paper_log, vcan0):
    first, second = tmp_path / "first.log", tmp_path / "second.log"
    split_log(paper_log, 7.0, first, second)  # theta is in the wet -> snow blend at 7 s
    config = gateway_config(tmp_path)
    state = tmp_path / "theta-state.json"
    gateway = procs.gateway(config)
    player = procs.start("canplayer-1", "canplayer", "-I", str(first), f"{vcan0}={vcan0}")
    assert player.wait_exit(60) == 0, player.text()
    # inputs stop: the filter holds theta; wait for a save after that (every state.save_interval_s)
    inputs_stopped = time.time()
    wait_until(
        lambda: (
            state.exists() and json.loads(state.read_text())["saved_at_s"] > inputs_stopped + 0.5
        ),
        "the state file to be saved after the inputs stopped",
    )
    gateway.popen.kill()  # SIGKILL: no shutdown handler runs
    gateway.wait_exit(30)
    assert gateway.popen.returncode == -9
    saved_theta = json.loads(state.read_text())["estimator"]["theta"]
    assert abs(saved_theta - 1.0) > 0.15  # the test can tell a restore from a fresh start

    listener = estimate_bus()
    try:
        again = procs.gateway(config, "gateway-2")
        line = again.wait_for(RESTORED)
        restored = RESTORED.search(line)
        assert restored is not None and restored["path"] == str(state)
        assert float(restored["theta"]) == pytest.approx(saved_theta, abs=5e-4)
        held = estimates(listener, 3)  # no inputs yet: the restored theta is held and sent
        flush(listener)
        player = procs.start("canplayer-2", "canplayer", "-I", str(second), f"{vcan0}={vcan0}")
        resumed = running_estimate(listener)
        assert player.wait_exit(60) == 0, player.text()
    finally:
        listener.shutdown()
    assert again.stop() == 0, again.text()
    print(f"HIL kill -9: saved theta {saved_theta:.4f}; held {held[0]}; resumed {resumed}")
    for values in held:
        assert values["status"] is Status.SENSOR_TIMEOUT
        assert values["theta"] == pytest.approx(saved_theta, abs=0.002)  # the signal's step
    assert resumed["theta"] == pytest.approx(saved_theta, abs=0.1)  # restarted from it
