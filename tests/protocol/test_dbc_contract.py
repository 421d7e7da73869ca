"""dbc/roadest.dbc is the contract: names, ids, senders, cycle times, units, ranges, comments."""

from __future__ import annotations

import cantools
import pytest

from roadest_can.errors import ConfigError
from roadest_can.protocol import Status, load_dbc
from roadest_can.resources import dbc_path

EXPECTED = {
    "WheelSpeed": (0x100, "ECU", 1, {"omega"}),
    "WheelTorque": (0x101, "ECU", 1, {"torque"}),
    "RoadEstimate": (
        0x300,
        "GW",
        10,
        {"theta", "mu_max", "v_est", "friction_force", "slip", "status"},
    ),
    "EstimatorStatus": (
        0x301,
        "GW",
        100,
        {
            "theta_std",
            "innovation",
            "rejected_format",
            "rejected_e2e",
            "rejected_value",
            "overruns",
        },
    ),
    "SimTruth": (0x7F0, "ECU", 10, {"theta", "v", "z"}),
    "RoadCondition": (
        0x302,
        "GW",
        10,
        {"road_class", "confidence", "theta_age", "tyre_force", "slip_driven"},
    ),
    "SimTruthCar": (
        0x7F1,
        "ECU",
        10,
        {
            "road_class",
            "theta_front",
            "theta_rear",
            "v_fine",
            "abs_active",
            "tcs_active",
            "braking",
        },
    ),  # fmt: skip
    "SimTruthTyre": (
        0x7F2,
        "ECU",
        10,
        {"mu_used", "slip_fl", "slip_fr", "slip_rl", "slip_rr", "excited"},
    ),
}


@pytest.fixture(scope="module")
def db() -> cantools.database.Database:
    return cantools.database.load_file(dbc_path(), strict=True)


def test_messages_ids_senders_cycle_times(db) -> None:
    assert {m.name for m in db.messages} == set(EXPECTED)
    for name, (frame_id, sender, cycle_ms, signals) in EXPECTED.items():
        message = db.get_message_by_name(name)
        assert message.frame_id == frame_id
        assert not message.is_extended_frame and not message.is_fd
        assert message.length <= 8
        assert message.senders == [sender]
        assert message.cycle_time == cycle_ms
        assert {s.name for s in message.signals} == signals | {"crc", "counter"}


def test_e2e_layout_crc_byte0_counter_low_nibble_byte1(db) -> None:
    for message in db.messages:
        crc = message.get_signal_by_name("crc")
        counter = message.get_signal_by_name("counter")
        assert (crc.start, crc.length, crc.byte_order) == (0, 8, "little_endian")
        assert (counter.start, counter.length, counter.byte_order) == (8, 4, "little_endian")


def test_every_signal_has_unit_range_and_comment(db) -> None:
    for message in db.messages:
        assert message.comment
        for signal in message.signals:
            assert signal.unit, f"{message.name}.{signal.name}"
            assert signal.minimum is not None and signal.maximum is not None
            assert signal.minimum < signal.maximum
            assert signal.comment, f"{message.name}.{signal.name}"


def test_resolutions(db) -> None:
    omega = db.get_message_by_name("WheelSpeed").get_signal_by_name("omega")
    torque = db.get_message_by_name("WheelTorque").get_signal_by_name("torque")
    assert omega.is_signed and omega.scale <= 0.01 and omega.minimum < 0 < 250 <= omega.maximum
    # the paper's torques are 0.5-3 N m: 1e-4 N m is below 0.02 % of them
    assert torque.is_signed and torque.scale <= 1e-4 and torque.minimum < 0 < torque.maximum
    theta = db.get_message_by_name("RoadEstimate").get_signal_by_name("theta")
    assert theta.scale <= 0.002 and theta.maximum >= 5


def test_status_value_table_matches_enum(db) -> None:
    status = db.get_message_by_name("RoadEstimate").get_signal_by_name("status")
    assert {int(k): str(v) for k, v in status.choices.items()} == {s.value: s.name for s in Status}


def test_loader_wraps_syntax_error_with_file_and_line(tmp_path) -> None:
    broken = tmp_path / "broken.dbc"
    text = dbc_path().read_text().replace(" SG_ omega : 16|24@1-", " SG_ omega : 16|24@@1-")
    broken.write_text(text)
    with pytest.raises(ConfigError) as info:
        load_dbc(broken)
    assert info.value.source == str(broken)
    assert info.value.item.startswith("line ")
    assert "syntax" in info.value.problem.lower()


def test_loader_wraps_strict_overlap_with_message_and_signal(tmp_path) -> None:
    broken = tmp_path / "overlap.dbc"
    text = dbc_path().read_text().replace(" SG_ omega : 16|24@1-", " SG_ omega : 8|24@1-")
    broken.write_text(text)
    with pytest.raises(ConfigError) as info:
        load_dbc(broken)
    assert str(broken) in str(info.value)
    assert "omega" in info.value.item or "omega" in info.value.problem
    assert "overlap" in info.value.problem.lower()


def test_loader_missing_file(tmp_path) -> None:
    with pytest.raises(ConfigError, match="not found"):
        load_dbc(tmp_path / "nope.dbc")


def test_ids_and_cycle_times_are_read_from_the_dbc_only(tmp_path):
    """The code has no frame id or cycle time of its own: a DBC that moves RoadEstimate and
    slows it down is what frame_id, cycle_time_s (and so the output schedule) report."""
    from roadest_can.gateway.config import OutputConfig
    from roadest_can.protocol.dbc import cycle_time_s, frame_id

    db = cantools.database.load_file(dbc_path())
    road = db.get_message_by_name("RoadEstimate")
    assert frame_id("RoadEstimate") == road.frame_id
    assert OutputConfig().road_estimate_period_s == road.cycle_time / 1000.0
    status = db.get_message_by_name("EstimatorStatus")
    assert OutputConfig().estimator_status_period_s == status.cycle_time / 1000.0
    text = dbc_path().read_text()
    moved = tmp_path / "moved.dbc"
    moved.write_text(
        text.replace(" 768 ", " 1000 ").replace('"GenMsgCycleTime" BO_ 1000 10;',
                                                '"GenMsgCycleTime" BO_ 1000 20;')
    )  # fmt: skip
    assert frame_id("RoadEstimate", moved) == 1000
    assert cycle_time_s("RoadEstimate", moved) == 0.020
    with pytest.raises(ConfigError, match="message NoSuchFrame: not in the DBC"):
        frame_id("NoSuchFrame")
