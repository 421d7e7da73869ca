"""Faults injected by the virtual ECU: the estimate barely moves, the counters say what happened."""

from __future__ import annotations

import pytest

from roadest_can.replay import replay

#: theta ISE may grow by at most this much over the clean run (measured: see docs/gateway.md)
ISE_MARGIN = 0.03


FAULTS = {
    "drop": ({"drop_fraction": 0.05}, set()),
    "crc": ({"corrupt_crc_fraction": 0.02}, {"crc_mismatch"}),
    "skip": ({"skip_counter_fraction": 0.01}, {"counter_jump"}),
    "repeat": ({"repeat_counter_fraction": 0.01}, {"counter_repeated"}),
    "foreign": ({"foreign_load_fps": 4000.0}, set()),
    "all": (
        {"drop_fraction": 0.02, "corrupt_crc_fraction": 0.01, "skip_counter_fraction": 0.005,
         "repeat_counter_fraction": 0.005, "foreign_load_fps": 2000.0},
        {"crc_mismatch", "counter_jump", "counter_repeated"},
    ),
}  # fmt: skip


@pytest.mark.parametrize("name", sorted(FAULTS))
def test_faults_are_counted_and_barely_move_the_estimate(make_log, config, score, tmp_path, name):
    faults, reasons = FAULTS[name]
    clean_log = make_log("paper")
    clean_out = tmp_path / "clean.log"
    replay(clean_log, clean_out, config)
    clean = score(clean_log, clean_out)

    log = make_log("paper", **faults)
    out = tmp_path / "faulty.log"
    report = replay(log, out, config)
    result = score(log, out)
    assert result.ise_theta < clean.ise_theta + ISE_MARGIN, (result, clean)
    for reason in reasons:
        assert report.rejected[reason] > 0, report.rejected
    allowed = reasons | {"counter_sync"}
    if "drop_fraction" in faults:  # 3+ drops in a row exceed max_delta: a jump, rightly
        allowed.add("counter_jump")
    unexpected = {r for r, n in report.rejected.items() if n} - allowed
    assert not unexpected, report.rejected
    # every frame of the log is counted once: unknown ids (skipped unparsed) are ignored ones
    assert report.frames_in == report.accepted + report.ignored + sum(report.rejected.values())
    if "foreign_load_fps" in faults:
        assert report.ignored > faults["foreign_load_fps"] * 10
    if "drop_fraction" in faults:
        assert report.accepted < 24002 * (1 - faults["drop_fraction"] / 2)
