"""HIL: the gateway on vcan0 with ``configs/hil/gateway_fd.yaml`` (``bus.fd`` and ``outputs.fd``).

``canplayer`` plays the first 4 s of a ``roadest-can ecu --scenario paper_100hz --log`` log
(classic input frames); the gateway's RoadEstimate and EstimatorStatus must come out as CAN FD
frames with bit-rate switch, decode to a running estimate, and reach no classic-only socket. A
CAN FD frame on the WheelSpeed id (the DBC declares it classic) is rejected and counted.
"""

from __future__ import annotations

import time

import can
import pytest
from hil_helpers import Procs, ecu_log, gateway_config, split_log, stats_lines
from vcan_helpers import CHANNEL, run_tool

from roadest_can.protocol.codec import decode_frame
from roadest_can.protocol.status import Status

pytestmark = pytest.mark.vcan

OUTPUT_IDS = (0x300, 0x301)


@pytest.fixture
def procs(tmp_path):
    started = Procs(tmp_path)
    yield started
    started.close()


def test_fd_config_sends_fd_frames_and_rejects_fd_inputs(procs, tmp_path, tmp_path_factory):
    log = ecu_log(tmp_path_factory, "--scenario", "paper_100hz")
    first = tmp_path / "first.log"
    split_log(log, 4.0, first, tmp_path / "rest.log")
    filters = [{"can_id": i, "can_mask": 0x7FF, "extended": False} for i in OUTPUT_IDS]
    fd_rx = can.Bus(interface="socketcan", channel=CHANNEL, fd=True, can_filters=filters)
    classic_rx = can.Bus(interface="socketcan", channel=CHANNEL, fd=False, can_filters=filters)
    try:
        gateway = procs.gateway(gateway_config(tmp_path, "gateway_fd.yaml"))
        player = procs.start("canplayer", "canplayer", "-I", str(first), f"{CHANNEL}={CHANNEL}")
        run_tool("cansend", CHANNEL, "100##1" + "00" * 5)  # WheelSpeed as CAN FD: wrong kind
        received = []  # read while it plays: a socket buffers only a few hundred frames
        tail_until = None
        while tail_until is None or time.monotonic() < tail_until:
            if (msg := fd_rx.recv(timeout=0.2)) is not None:
                received.append(msg)
            if tail_until is None and not player.alive():
                tail_until = time.monotonic() + 1.0  # a last EstimatorStatus after the play
        assert player.wait_exit(60) == 0, player.text()
        classic = classic_rx.recv(timeout=0.5)
        assert gateway.stop() == 0, gateway.text()
    finally:
        fd_rx.shutdown()
        classic_rx.shutdown()

    assert classic is None  # FD frames never reach a classic socket
    assert len(received) > 50
    assert all(m.is_fd and m.bitrate_switch for m in received)
    decoded = [decode_frame(m) for m in received]
    estimates = [v for name, v in decoded if name == "RoadEstimate"]
    statuses = [v for name, v in decoded if name == "EstimatorStatus"]
    assert estimates and statuses
    assert any(v["status"] in (Status.OK, Status.CONVERGING) for v in estimates)
    assert max(v["theta"] for v in estimates) > 1.1  # it followed the step to wet (1.25) at 2 s
    assert statuses[-1]["rejected_format"] == 1  # the FD WheelSpeed
    final = stats_lines(gateway.text())[-1]
    assert final["rejected"] == "fd_mismatch=1"
