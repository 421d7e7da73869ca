"""Where the live gateway's loop thread CPU goes, part by part.

:class:`PartTimedDaemon` is the real :class:`~roadest_can.gateway.daemon.GatewayDaemon` with each
part of its loop timed on the thread's CPU clock (``time.thread_time``): the wake-up (the
scheduler's wait, the sleep's own system time included), the bus's receive and send calls
(python-can's; on the virtual bus its queue and its deep copy for each peer), the link around
them, the input gate (``core.on_frame``), the core's tick (estimator, estimate, encoding), the
status file (once a second) and the rest of the loop (watchdog, clock reads, the loop's own
statements and, since timing is not free, the timer calls' own cost); and, within those, the
cyclic garbage collector's runs in the loop thread. Used by
``benchmarks/vehicle_bench.py`` for one extra run beside the untimed ones.
"""

from __future__ import annotations

import gc
import threading
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field
from typing import Any

import can

from roadest_can.gateway import daemon as daemon_module
from roadest_can.gateway.daemon import GatewayDaemon
from roadest_can.gateway.scheduler import DeadlineScheduler

#: the parts in the order of a tick
PARTS = (
    "wake", "bus_recv", "link_recv", "gate", "core", "bus_send", "link_send", "status", "rest",
)  # fmt: skip


@dataclass
class PartTimes:
    """CPU seconds of the loop thread by part, and the counts behind them."""

    cpu_s: dict[str, float] = field(default_factory=lambda: dict.fromkeys(PARTS, 0.0))
    ticks: int = 0
    frames_in: int = 0
    frames_out: int = 0
    #: the cyclic collector's runs in the loop thread (inside the parts above): count, CPU s
    gc_collections: int = 0
    gc_cpu_s: float = 0.0

    def add(self, part: str, seconds: float) -> None:
        self.cpu_s[part] += seconds


class _TimedBus:
    """The link's ``can.BusABC`` with ``recv`` and ``send`` timed into ``times``."""

    def __init__(self, bus: can.BusABC, daemon: PartTimedDaemon) -> None:
        self.bus = bus
        self.daemon = daemon  # its parts (replaced when the measurement starts)

    def recv(self, timeout: float | None = None) -> can.Message | None:
        t0 = time.thread_time()
        try:
            return self.bus.recv(timeout)
        finally:
            self.daemon.parts.add("bus_recv", time.thread_time() - t0)

    def send(self, msg: can.Message, timeout: float | None = None) -> None:
        t0 = time.thread_time()
        try:
            self.bus.send(msg, timeout)
        finally:
            self.daemon.parts.add("bus_send", time.thread_time() - t0)

    def __getattr__(self, name: str) -> Any:
        return getattr(self.bus, name)


class PartTimedDaemon(GatewayDaemon):
    """The gateway daemon with its loop's parts timed (:attr:`parts`)."""

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        super().__init__(*args, **kwargs)
        self.parts = PartTimes()

    def run(self) -> int:
        started: list[float] = []

        def collecting(phase: str, info: dict[str, int]) -> None:
            if threading.get_ident() != loop_thread:
                return
            if phase == "start":
                started.append(time.thread_time())
            elif started:
                self.parts.gc_collections += 1
                self.parts.gc_cpu_s += time.thread_time() - started.pop()

        loop_thread = threading.get_ident()
        gc.callbacks.append(collecting)
        try:
            with _timed_waits(self):
                return super().run()
        finally:
            gc.callbacks.remove(collecting)

    def _tick(self, t_s: float) -> None:
        link, core, parts = self.link, self.core, self.parts
        assert link is not None
        bus = link._bus
        if bus is not None and not isinstance(bus, _TimedBus):
            link._bus = _TimedBus(bus, self)  # type: ignore[assignment]
        t0 = time.thread_time()
        frames = link.drain()
        t1 = time.thread_time()
        for frame in frames:
            core.on_frame(frame)
        t2 = time.thread_time()
        out = core.tick(t_s, link.healthy)
        t3 = time.thread_time()
        for msg in out:
            link.send(msg)
        t4 = time.thread_time()
        parts.add("link_recv", t1 - t0)  # bus_recv is taken out in :meth:`breakdown`
        parts.add("gate", t2 - t1)
        parts.add("core", t3 - t2)
        parts.add("link_send", t4 - t3)
        parts.ticks += 1
        parts.frames_in += len(frames)
        parts.frames_out += len(out)

    def _write_status(self, *args: Any, **kwargs: Any) -> None:
        t0 = time.thread_time()
        try:
            super()._write_status(*args, **kwargs)
        finally:
            self.parts.add("status", time.thread_time() - t0)

    def breakdown(self, loop_cpu_s: float, wall_s: float) -> dict[str, Any]:
        """The parts as shares of one core over ``wall_s`` and µs per tick, the loop thread's
        ``loop_cpu_s`` over the same time setting the rest."""
        cpu = dict(self.parts.cpu_s)
        cpu["link_recv"] -= cpu["bus_recv"]
        cpu["link_send"] -= cpu["bus_send"]
        cpu["rest"] = loop_cpu_s - sum(v for k, v in cpu.items() if k != "rest")
        ticks = max(self.parts.ticks, 1)
        return {
            "gc_collections": self.parts.gc_collections,
            "gc_share_of_one_core": self.parts.gc_cpu_s / wall_s,
            "ticks": self.parts.ticks,
            "frames_in": self.parts.frames_in,
            "frames_out": self.parts.frames_out,
            "share_of_one_core": {k: v / wall_s for k, v in cpu.items()},
            "us_per_tick": {k: 1e6 * v / ticks for k, v in cpu.items()},
        }


@contextmanager
def _timed_waits(daemon: PartTimedDaemon) -> Iterator[None]:
    """The daemon's scheduler with its ``wait`` timed as the ``wake`` part."""

    class TimedScheduler(DeadlineScheduler):
        def wait(self, should_stop: Callable[[], bool] | None = None) -> float:
            t0 = time.thread_time()
            try:
                return super().wait(should_stop)
            finally:
                daemon.parts.add("wake", time.thread_time() - t0)

    original = daemon_module.DeadlineScheduler
    daemon_module.DeadlineScheduler = TimedScheduler  # type: ignore[misc]
    try:
        yield
    finally:
        daemon_module.DeadlineScheduler = original  # type: ignore[misc]


def main(argv: list[str] | None = None) -> int:
    """One vehicle-mode live run with its parts timed (``benchmarks/vehicle_bench.py``'s), printed::

    .venv/bin/python benchmarks/live_parts.py [--seconds 10] [--no-freeze]

    ``--no-freeze``: without the daemon's start-up ``gc.freeze`` (what the collector then costs
    the loop thread)."""
    import argparse
    import json
    import logging

    from benchmarks import vehicle_bench

    parser = argparse.ArgumentParser(description="the live gateway's loop by part")
    parser.add_argument("--seconds", type=float, default=10.0)
    parser.add_argument("--no-freeze", action="store_true")
    args = parser.parse_args(argv)
    logging.disable(logging.WARNING)  # the scenario's rate-limited input warnings
    log = vehicle_bench.OUT_DIR / "car_hil.log"
    vehicle_bench.OUT_DIR.mkdir(parents=True, exist_ok=True)
    vehicle_bench.ecu_log("car_hil", log)
    frames = vehicle_bench._input_frames(log)
    frames = [m for m in frames if m.timestamp - frames[0].timestamp < args.seconds]
    if args.no_freeze:
        daemon_module._freeze_startup_objects = lambda: None  # type: ignore[assignment]
    result = vehicle_bench.live_once(frames, 100.0, "parts-cli", parts=True)
    print(json.dumps({k: result[k] for k in ("cpu_share_of_one_core", "lateness_us", "parts")},
                     indent=1))  # fmt: skip
    return 0


if __name__ == "__main__":
    import sys
    from pathlib import Path

    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
    sys.exit(main())
