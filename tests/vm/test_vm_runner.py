"""Host-side pieces of the runner and the cache: guest environment, run directories, cache dir."""

from __future__ import annotations

from pathlib import Path

import pytest

from roadest_vm import cache, runner, vcan


def test_guest_env_passes_a_selection_and_marks_the_guest(monkeypatch):
    monkeypatch.setenv("PATH", "/usr/bin:/bin")
    monkeypatch.setenv("CI", "true")
    monkeypatch.setenv("ROADEST_VCAN", "auto")
    monkeypatch.setenv("SOME_SECRET_TOKEN", "x")
    monkeypatch.setenv(cache.ENV_VAR, "/elsewhere")
    env = runner.guest_env({"EXTRA": "1"})
    assert env["ROADEST_IN_VM"] == "1" and env["CI"] == "true" and env["EXTRA"] == "1"
    assert env["ROADEST_VCAN"] == "auto"
    assert env["PATH"] == "/usr/bin:/bin:/usr/sbin:/sbin"  # `ip` lives in /usr/sbin
    assert "SOME_SECRET_TOKEN" not in env and cache.ENV_VAR not in env


def test_new_share_keeps_only_the_last_runs(tmp_path):
    shares = [runner.new_share(tmp_path) for _ in range(runner.KEEP_RUNS + 3)]
    assert len(set(shares)) == len(shares)
    left = sorted((tmp_path / "runs").iterdir())
    assert len(left) == runner.KEEP_RUNS + 1 and shares[-1] in left


def test_cache_dir_choice(monkeypatch, tmp_path):
    assert cache.cache_dir({cache.ENV_VAR: str(tmp_path)}) == tmp_path
    monkeypatch.setattr(cache, "_CHECKOUT", tmp_path / "not-a-checkout")
    assert cache.cache_dir({"XDG_CACHE_HOME": "/x"}) == Path("/x/roadest-can/vm")


def test_digest_is_stable_and_unambiguous():
    assert cache.digest(["ab", "c"]) == cache.digest([b"ab", b"c"])
    assert cache.digest(["ab", "c"]) != cache.digest(["a", "bc"])
    assert len(cache.digest([])) == 16


def test_tail_keeps_the_last_lines():
    assert runner.tail("\n".join(map(str, range(100))), 3) == "97\n98\n99"


def test_native_vcan_problem_names_the_missing_interface(tmp_path):
    assert "no network interface rdtest0" in vcan.native_vcan_problem("rdtest0", tmp_path)
    (tmp_path / "rdtest0").mkdir()  # listed, but not a real CAN interface of this kernel
    assert "cannot bind" in vcan.native_vcan_problem("rdtest0", tmp_path)


@pytest.mark.parametrize("value", ["0", "x"])
def test_cpu_count_from_the_environment(monkeypatch, value):
    monkeypatch.setenv("ROADEST_VM_CPUS", value)
    if value == "x":
        with pytest.raises(runner.VmError, match="whole number"):
            runner._cpus()
    else:
        assert runner._cpus() == 1


def test_the_emulator_runs_ahead_of_the_hosts_other_work_where_allowed(monkeypatch):
    argv = ["qemu-system-x86_64", "-accel", "tcg"]
    monkeypatch.setattr(runner.os, "geteuid", lambda: 0)
    assert runner.prioritised(argv) == ["nice", "-n", str(runner.QEMU_NICENESS), *argv]
    assert runner.QEMU_NICENESS < 0
    monkeypatch.setattr(runner.os, "geteuid", lambda: 1000)  # a user cannot raise priority
    assert runner.prioritised(argv) == argv
