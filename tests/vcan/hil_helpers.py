"""Helpers of the hardware-in-the-loop tests: roadest-can processes, configs, waiting on logs.

Every roadest-can part runs as its own process (``python -m roadest_can ...``) on the real vcan0,
as on a vehicle; the tests talk to them only through the bus, their logs, and their status and
state files. Waits are generous and never timed assertions: inside the emulated VM Python is
13-50x slower than natively (``import numpy, cantools, can`` alone takes about 8 s there).
"""

from __future__ import annotations

import json
import re
import signal
import subprocess
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import pytest
import yaml

from roadest_can.canlog import iter_log
from roadest_can.protocol.codec import decode_frame

REPO = Path(__file__).resolve().parents[2]
HIL_CONFIGS = REPO / "configs" / "hil"
#: s; a process start (imports) plus the slowest thing it does before it says it is ready
START_TIMEOUT_S = 120.0
STOP_TIMEOUT_S = 30.0
GATEWAY_READY = "gateway running on"
SCORER_READY = "scoring on"
STATS_RE = re.compile(r"status=(?P<status>\S+) theta=(?P<theta>\S+) .*")


@dataclass
class Proc:
    """One roadest-can (or can-utils) process with its combined output in ``log``."""

    name: str
    popen: subprocess.Popen[bytes]
    log: Path

    def text(self) -> str:
        return self.log.read_text(errors="replace") if self.log.exists() else ""

    def alive(self) -> bool:
        return self.popen.poll() is None

    def wait_for(self, needle: str | re.Pattern[str], timeout_s: float = START_TIMEOUT_S) -> str:
        """The first log line containing ``needle`` (a string or a regex); fails on timeout/exit."""
        deadline = time.monotonic() + timeout_s
        while True:
            for line in self.text().splitlines():
                if needle.search(line) if isinstance(needle, re.Pattern) else needle in line:
                    return line
            if not self.alive():
                pytest.fail(f"{self.name} exited {self.popen.returncode} before {needle!r}:\n"
                            f"{self.text()[-3000:]}")  # fmt: skip
            if time.monotonic() > deadline:
                pytest.fail(f"{self.name}: no {needle!r} within {timeout_s:.0f} s:\n"
                            f"{self.text()[-3000:]}")  # fmt: skip
            time.sleep(0.2)

    def wait_exit(self, timeout_s: float = START_TIMEOUT_S) -> int:
        try:
            return self.popen.wait(timeout_s)
        except subprocess.TimeoutExpired:
            pytest.fail(
                f"{self.name} still running after {timeout_s:.0f} s:\n{self.text()[-3000:]}"
            )

    def stop(self, sig: int = signal.SIGTERM) -> int:
        """Send ``sig`` and wait for the exit (bounded); returns the exit status."""
        if self.alive():
            self.popen.send_signal(sig)
        return self.wait_exit(STOP_TIMEOUT_S)


@dataclass
class Procs:
    """Starts processes into ``directory``; whatever is still running at the end is killed."""

    directory: Path
    started: list[Proc] = field(default_factory=list)

    def start(self, name: str, *argv: str) -> Proc:
        log = self.directory / f"{name}.out"
        with log.open("wb") as out:
            popen = subprocess.Popen(
                list(argv), stdout=out, stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL
            )
        proc = Proc(name, popen, log)
        self.started.append(proc)
        return proc

    def roadest(self, name: str, *args: str) -> Proc:
        """``python -m roadest_can <args>`` (INFO logging: the tests read its lines)."""
        return self.start(name, sys.executable, "-m", "roadest_can", *args)

    def gateway(self, config: Path, name: str = "gateway", *extra: str) -> Proc:
        """A gateway on vcan0 with ``config``, once it says it is running."""
        proc = self.roadest(name, "gateway", "--config", str(config), *extra)
        proc.wait_for(GATEWAY_READY)
        return proc

    def close(self) -> None:
        for proc in self.started:
            if proc.alive():
                proc.popen.kill()
                proc.popen.wait(STOP_TIMEOUT_S)


def gateway_config(directory: Path, base: str = "gateway_100hz.yaml", **sections: Any) -> Path:
    """A copy of ``configs/hil/<base>`` with state and status files in ``directory``.

    ``sections`` update the YAML's sections key by key, e.g. ``bus={"fd": True}``.
    """
    mapping = yaml.safe_load((HIL_CONFIGS / base).read_text())
    mapping["state"] = dict(
        mapping.get("state") or {},
        file=str(directory / "theta-state.json"),
        status_file=str(directory / "status.json"),
    )
    for section, values in sections.items():
        mapping[section] = dict(mapping.get(section) or {}, **values)
    path = directory / f"gateway-{base}"
    path.write_text(yaml.safe_dump(mapping, sort_keys=False))
    return path


def wait_until(predicate: Callable[[], Any], what: str, timeout_s: float = START_TIMEOUT_S) -> Any:
    """Poll ``predicate`` until it returns something truthy; fail with ``what`` on timeout."""
    deadline = time.monotonic() + timeout_s
    while True:
        value = predicate()
        if value:
            return value
        if time.monotonic() > deadline:
            pytest.fail(f"timed out after {timeout_s:.0f} s waiting for {what}")
        time.sleep(0.2)


def stats_lines(text: str) -> list[dict[str, str]]:
    """The gateway's stats lines (``key=value ...``) as dicts, in order."""
    out = []
    for line in text.splitlines():
        at = line.find(" status=")
        if at < 0 or " accepted=" not in line:
            continue
        out.append(dict(part.split("=", 1) for part in line[at + 1 :].split() if "=" in part))
    return out


def parse_stats(line: str) -> dict[str, str]:
    """A stats line (``status=... accepted=... rejected=a=1,b=2 ...``) as a dict."""
    return dict(part.split("=", 1) for part in line.split() if "=" in part)


def rejected_total(stats: dict[str, str]) -> int:
    rejected = stats.get("rejected", "none")
    return 0 if rejected == "none" else sum(int(r.split("=")[1]) for r in rejected.split(","))


def wait_settled(status_file: Path, quiet_s: float = 2.0) -> dict[str, str]:
    """The gateway's stats (from its status file) once two of its writes ``quiet_s`` or more
    apart (by the writes' own times: a stalled loop writes nothing) show the same frames read,
    every one judged (accepted, ignored or rejected): a gateway starved of CPU works through
    the frames queued for it later than the sender sent them."""
    first: dict[str, Any] = {}

    def settled() -> dict[str, str] | None:
        status = read_status_file(status_file)
        stats = parse_stats(status["detail"]) if status else {}
        if status is None or "rx" not in stats:
            return None
        written_s = float(status["updated_monotonic_s"])
        if stats["rx"] != first.get("rx"):
            first.update(rx=stats["rx"], written_s=written_s)
            return None
        judged = int(stats["accepted"]) + int(stats["ignored"]) + rejected_total(stats)
        quiet = written_s - first["written_s"] >= quiet_s
        return stats if quiet and judged == int(stats["rx"]) else None

    return wait_until(settled, "the gateway to judge every frame it received")


def wait_read_all(status_file: Path, sent: int, timeout_s: float = 300.0) -> dict[str, str]:
    """The gateway's stats once it has read (or its socket has counted dropped) all ``sent``
    frames on its input ids and judged every one (:func:`wait_settled`). A starved gateway
    reads its queue long after the sender has finished, so how long that takes is not assumed;
    ``timeout_s`` only ends a run that never gets there (a lost frame: the books then say so)."""

    def read_all() -> bool:
        status = read_status_file(status_file)
        stats = parse_stats(status["detail"]) if status else {}
        if "rx" not in stats:
            return False
        dropped = stats.get("rx_dropped", "-")
        return int(stats["rx"]) + (0 if dropped == "-" else int(dropped)) >= sent

    wait_until(read_all, f"the gateway to read the {sent} input frames sent", timeout_s)
    return wait_settled(status_file)


def read_status_file(path: Path) -> dict[str, Any] | None:
    """The gateway's health status JSON, or None while it is absent or being replaced."""
    try:
        return json.loads(path.read_text())
    except (OSError, ValueError):
        return None


def estimates_in(path: Path, ids: tuple[int, ...] = (0x300,)) -> list[tuple[float, dict[str, Any]]]:
    """``(timestamp, signals)`` of the gateway frames with ``ids`` in a candump log."""
    out = []
    for frame in iter_log(path, ids):
        if frame.arbitration_id in ids and not frame.is_extended_id:
            _, values = decode_frame(frame)  # type: ignore[arg-type]  # same attributes
            out.append((frame.timestamp, values))
    return out


def write_lines(path: Path, lines: list[str]) -> Path:
    path.write_text("".join(f"{line}\n" for line in lines))
    return path


def split_log(path: Path, at_s: float, first: Path, second: Path) -> None:
    """Split a candump log at ``at_s`` seconds after its first frame into two logs."""
    lines = path.read_text().splitlines()
    t0 = float(lines[0].split()[0][1:-1])
    head = [ln for ln in lines if float(ln.split()[0][1:-1]) - t0 < at_s]
    write_lines(first, head)
    write_lines(second, lines[len(head) :])


_ECU_LOGS: dict[tuple[str, ...], Path] = {}


def ecu_log(factory: pytest.TempPathFactory, *args: str) -> Path:
    """``roadest-can ecu --log`` of the given arguments, made once per test session."""
    if args not in _ECU_LOGS:
        path = factory.mktemp("ecu") / "ecu.log"
        done = subprocess.run(
            [sys.executable, "-m", "roadest_can", "ecu", *args, "--log", str(path)],
            capture_output=True, text=True, timeout=600, check=False,
        )  # fmt: skip
        if done.returncode != 0:
            pytest.fail(f"roadest-can ecu {' '.join(args)} exited {done.returncode}:\n"
                        f"{done.stderr[-3000:]}")  # fmt: skip
        _ECU_LOGS[args] = path
    return _ECU_LOGS[args]
