"""The sd_notify client against a real AF_UNIX datagram socket, as systemd provides it."""

from __future__ import annotations

import logging
import os
import socket
import subprocess
import sys
import uuid

import pytest

from roadest_can.systemd.notify import Notifier, Watchdog, notify_address, watchdog_interval_s


def test_ready_status_stopping_reach_the_socket(notify_listener):
    with Notifier.from_environ(notify_listener.env()) as notifier:
        assert notifier.enabled
        assert notifier.ready(status="bus socketcan:vcan0 open")
        assert notifier.status("estimate valid\nsecond line")
        assert notifier.stopping()
    assert notify_listener.assignments() == [
        ["READY=1", "STATUS=bus socketcan:vcan0 open"],
        ["STATUS=estimate valid second line"],
        ["STOPPING=1"],
    ]


def test_reloading_carries_monotonic_usec(notify_listener):
    with Notifier.from_environ(notify_listener.env()) as notifier:
        assert notifier.reloading(monotonic_usec_now=123456789, status="reloading config")
        assert notifier.reloading()  # reads CLOCK_MONOTONIC itself
        assert notifier.ready()
    explicit, implicit, ready = notify_listener.assignments()
    assert explicit == ["RELOADING=1", "MONOTONIC_USEC=123456789", "STATUS=reloading config"]
    assert implicit[0] == "RELOADING=1"
    assert implicit[1].startswith("MONOTONIC_USEC=") and int(implicit[1].split("=")[1]) > 0
    assert ready == ["READY=1"]


def test_abstract_socket_name_with_at_sign():
    name = f"roadest-can-test-{uuid.uuid4().hex}"
    with socket.socket(socket.AF_UNIX, socket.SOCK_DGRAM) as listener:
        listener.bind("\0" + name)
        listener.setblocking(False)
        assert notify_address({"NOTIFY_SOCKET": "@" + name}) == "\0" + name
        with Notifier.from_environ({"NOTIFY_SOCKET": "@" + name}) as notifier:
            assert notifier.ready()
        assert listener.recv(4096) == b"READY=1"


@pytest.mark.parametrize("value", ["", "relative/path", "vsock:2:1234"])
def test_unusable_or_missing_notify_socket_is_a_no_op(value):
    notifier = Notifier.from_environ({"NOTIFY_SOCKET": value} if value else {})
    assert not notifier.enabled
    assert notifier.ready() is False
    assert notifier.watchdog() is False
    watchdog = Watchdog(notifier, 1.0)
    assert not watchdog.enabled and watchdog.tick(0.0) is False


def test_rejects_malformed_assignments(notify_listener):
    with Notifier.from_environ(notify_listener.env()) as notifier:
        with pytest.raises(ValueError):
            notifier.notify("READY")
        with pytest.raises(ValueError):
            notifier.notify("READY=1\nWATCHDOG=1")
    assert notify_listener.assignments() == []


def test_send_failure_never_raises_and_is_logged_once(notify_listener, caplog):
    path = notify_listener.path
    notifier = Notifier.from_environ(notify_listener.env())
    notify_listener.close()
    path.unlink()  # systemd went away
    with caplog.at_level(logging.INFO, logger="roadest_can.systemd.notify"):
        results = [notifier.watchdog() for _ in range(50)]
        assert results == [False] * 50
        assert notifier.failed_total == 50
        warnings = [r for r in caplog.records if r.levelno == logging.WARNING]
        assert len(warnings) == 1
        with socket.socket(socket.AF_UNIX, socket.SOCK_DGRAM) as back:
            back.bind(str(path))
            assert notifier.watchdog() is True
            assert back.recv(4096) == b"WATCHDOG=1"
    assert any("works again after 50" in r.getMessage() for r in caplog.records)
    notifier.close()


def test_full_receive_queue_does_not_block(notify_listener):
    """systemd not reading must not stall the daemon loop: sends fail fast instead."""
    with Notifier.from_environ(notify_listener.env()) as notifier:
        results = [notifier.status("x" * 1000) for _ in range(5000)]
    assert results[0] is True
    assert results[-1] is False  # the queue filled up; the call returned instead of blocking
    assert notifier.failed_total == results.count(False)


@pytest.mark.parametrize(
    ("env", "expected_s"),
    [
        ({"WATCHDOG_USEC": "2000000"}, 1.0),
        ({"WATCHDOG_USEC": "3000000", "WATCHDOG_PID": "4242"}, 1.5),
        ({"WATCHDOG_USEC": "3000000", "WATCHDOG_PID": "4243"}, None),  # meant for another process
        ({"WATCHDOG_USEC": "3000000", "WATCHDOG_PID": "main"}, None),
        ({"WATCHDOG_USEC": "0"}, None),
        ({"WATCHDOG_USEC": "-5"}, None),
        ({"WATCHDOG_USEC": "2s"}, None),
        ({}, None),
    ],
)
def test_watchdog_interval_is_half_of_watchdog_usec(env, expected_s):
    assert watchdog_interval_s(env, pid=4242) == expected_s


def test_watchdog_cadence_follows_the_loop_time(notify_listener):
    notifier = Notifier.from_environ(notify_listener.env())
    watchdog = Watchdog.from_environ(notifier, notify_listener.env(WATCHDOG_USEC="2000000"), pid=7)
    assert watchdog.interval_s == 1.0
    loop_times_s = [0.25 * i for i in range(13)]  # a loop ticking every 0.25 s from 0 to 3 s
    sent_at_s = [t for t in loop_times_s if watchdog.tick(t)]
    assert sent_at_s == [0.0, 1.0, 2.0, 3.0]
    assert notify_listener.assignments() == [["WATCHDOG=1"]] * 4
    assert watchdog.sent == 4
    notifier.close()


def test_stalled_loop_sends_no_keepalive(notify_listener):
    notifier = Notifier.from_environ(notify_listener.env())
    watchdog = Watchdog(notifier, 1.0)
    assert [watchdog.tick(t) for t in (100.0, 100.5, 101.0)] == [True, False, True]
    assert len(notify_listener.assignments()) == 2
    # The loop stalls: nothing ticks the watchdog, so nothing reaches systemd; there is no thread.
    assert notify_listener.assignments() == []
    # Back at 107 s: one keep-alive, not a burst for the missed ones, then the cadence.
    assert [watchdog.tick(t) for t in (107.0, 107.5, 107.9, 108.0)] == [True, False, False, True]
    assert notify_listener.assignments() == [["WATCHDOG=1"]] * 2
    notifier.close()


def test_jittery_loop_keeps_a_drift_free_cadence(notify_listener):
    notifier = Notifier.from_environ(notify_listener.env())
    watchdog = Watchdog(notifier, 1.0)
    loop_times_s = [0.0, 1.1, 2.05, 2.9, 3.0, 4.3, 5.0]
    sent = [t for t in loop_times_s if watchdog.tick(t)]
    # due at 0, 1, 2, 3, 4, 5: late ticks do not push the later deadlines back
    assert sent == [0.0, 1.1, 2.05, 3.0, 4.3, 5.0]
    notifier.close()


def test_watchdog_rejects_nonpositive_interval(notify_listener):
    notifier = Notifier.from_environ(notify_listener.env())
    with pytest.raises(ValueError):
        Watchdog(notifier, 0.0)
    notifier.close()


def test_child_process_notifies_as_the_main_pid(notify_listener):
    """The environment path end to end, as systemd starts the service (NotifyAccess=main)."""
    code = (
        "from roadest_can.systemd.notify import Notifier, Watchdog\n"
        "n = Notifier.from_environ()\n"
        "w = Watchdog.from_environ(n)\n"
        "assert w.interval_s == 0.75, w.interval_s\n"
        "n.ready(status='up')\n"
        "assert w.tick(0.0) and not w.tick(0.5) and w.tick(0.75)\n"
        "n.stopping()\n"
    )
    env = {**os.environ, **notify_listener.env(WATCHDOG_USEC="1500000")}
    env.pop("WATCHDOG_PID", None)
    with subprocess.Popen(
        [sys.executable, "-c", code], env=env, stderr=subprocess.PIPE, text=True
    ) as proc:
        _out, err = proc.communicate(timeout=60)
    assert proc.returncode == 0, err
    messages = notify_listener.pending()
    assert [items for _pid, items in messages] == [
        ["READY=1", "STATUS=up"],
        ["WATCHDOG=1"],
        ["WATCHDOG=1"],
        ["STOPPING=1"],
    ]
    assert {pid for pid, _items in messages} == {proc.pid}
