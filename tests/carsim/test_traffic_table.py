"""configs/traffic/rav4_2019.yaml is what scripts/car_traffic_from_log.py makes of the recording."""

from __future__ import annotations

import runpy
import sys

import pytest

from roadest_can.resources import data_root


def test_the_committed_table_is_the_scripts_output(
    monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    root = data_root()
    log = root / "data/rav4_2019/2020-02-03-14-31-11_rav4_2019.candump.log"
    script = root / "scripts/car_traffic_from_log.py"
    monkeypatch.setattr(sys, "argv", [str(script), str(log), "can0"])
    with pytest.raises(SystemExit) as done:
        runpy.run_path(str(script), run_name="__main__")
    assert done.value.code == 0
    made = capsys.readouterr().out
    committed = (root / "configs/traffic/rav4_2019.yaml").read_text()
    # the table names the log by its file name only, so the output does not depend on the path
    assert made == committed
