"""`roadest-can ecu` plays a car scenario onto a bus in real time (python-can's virtual bus)."""

from __future__ import annotations

from collections import Counter
from pathlib import Path

import can
import yaml

from roadest_can.carsim import frames as fr
from roadest_can.cli import main
from roadest_can.resources import data_root


def test_car_frames_played_onto_a_bus(tmp_path: Path) -> None:
    mapping = yaml.safe_load((data_root() / "configs/scenarios/car_dry_to_wet.yaml").read_text())
    mapping.update(duration_s=0.25)
    scenario = tmp_path / "quarter_second.yaml"
    scenario.write_text(yaml.safe_dump(mapping))
    log = tmp_path / "same.log"
    assert main(["ecu", "--scenario", str(scenario), "--log", str(log)]) == 0
    expected = Counter(line.split()[2].split("#")[0] for line in log.read_text().splitlines())
    receiver = can.Bus(interface="virtual", channel="carsim_rt", receive_own_messages=False)
    try:
        # a late frame is never skipped here (--max-late 10 s): the count cannot depend on load
        assert main(["ecu", "--scenario", str(scenario), "--bus", "virtual:carsim_rt",
                     "--max-late", "10"]) == 0  # fmt: skip
        got: Counter[str] = Counter()
        while (msg := receiver.recv(timeout=0.0)) is not None:
            got[f"{msg.arbitration_id:03X}"] += 1
    finally:
        receiver.shutdown()
    assert got == expected
    assert got[f"{fr.WHEEL_SPEEDS_ID:03X}"] in (20, 21)  # 80 Hz for 0.25 s
