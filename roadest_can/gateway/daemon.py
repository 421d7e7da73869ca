"""The live gateway: bus in, fixed-rate estimator loop, bus out; systemd-aware.

Only this module reads the clock (through the scheduler). The loop runs on absolute deadlines
(``next += period``), drains the receive queue, hands the frames and the tick time to the core,
sends what the core returns, feeds the systemd watchdog and, at their own intervals, logs a stats
line, rewrites the health-check status file and saves theta to the state file.

Signals: SIGTERM/SIGINT stop the loop (within one tick; the bus thread is joined with a timeout,
so shutdown is bounded); a second SIGINT exits at once. SIGHUP reloads the config file: a broken
new config is logged and the running one kept.
"""

from __future__ import annotations

import gc
import logging
import math
import os
import signal
import threading
import time
from pathlib import Path
from types import FrameType

from roadest_can.errors import RoadestError
from roadest_can.gateway.assembly import build_core
from roadest_can.gateway.buslink import BusLink
from roadest_can.gateway.config import GatewayConfig, load_gateway_config
from roadest_can.gateway.core import GatewayCore
from roadest_can.gateway.scheduler import DeadlineScheduler, set_timer_slack
from roadest_can.gateway.state_file import load_state, save_state
from roadest_can.gateway.vehicle_core import VehicleCore
from roadest_can.systemd.notify import Notifier, Watchdog
from roadest_can.systemd.status_file import ServiceState, ServiceStatus, write_status

log = logging.getLogger(__name__)

#: s; wall clock steps larger than this re-anchor the tick time base
CLOCK_STEP_TOLERANCE_S = 0.5
#: s; how often a wait that signals cannot cut short looks for a stop request
STOP_POLL_S = 0.05


class GatewayDaemon:
    """One gateway process. ``run()`` returns the exit status."""

    def __init__(
        self,
        config: GatewayConfig,
        config_path: Path | None = None,
        bus_override: str | None = None,
        max_runtime_s: float | None = None,
    ) -> None:
        self.config = config
        self.config_path = config_path
        self.bus_override = bus_override
        self.max_runtime_s = max_runtime_s
        self.core: GatewayCore | VehicleCore = build_core(config)
        #: ``--vehicle`` and ``--signal-map`` (kept over a reload)
        self.vehicle_flags: tuple[str | None, str | None] = (None, None)
        self.stop_requested = threading.Event()
        self._reload_requested = False
        self._sigint_count = 0
        self.notifier = Notifier.from_environ()
        self.watchdog = Watchdog.from_environ(self.notifier)
        self.link: BusLink | None = None
        self.scheduler: DeadlineScheduler | None = None
        self._status_file_ok = True
        #: the stats line as the loop ended (bus state before the link closed); None before
        self.final_stats: str | None = None
        state = config.state_file()
        if state is not None:
            snapshot = load_state(state)
            if snapshot is not None:
                self.core.restore(snapshot)
                log.info("restored theta=%.3f from %s", snapshot["theta"], state)

    # -- signals --------------------------------------------------------------------------------
    def install_signal_handlers(self) -> None:
        signal.signal(signal.SIGTERM, self._on_stop)
        signal.signal(signal.SIGINT, self._on_stop)
        signal.signal(signal.SIGHUP, self._on_hup)

    def _on_stop(self, signum: int, frame: FrameType | None) -> None:
        if signum == signal.SIGINT:
            self._sigint_count += 1
            if self._sigint_count > 1:
                raise KeyboardInterrupt  # second Ctrl-C: leave now
        self.stop_requested.set()

    def _on_hup(self, signum: int, frame: FrameType | None) -> None:
        self._reload_requested = True

    # -- main loop ------------------------------------------------------------------------------
    def run(self) -> int:
        config = self.config
        _freeze_startup_objects()  # the start-up objects, before the loop allocates any
        started = time.monotonic()  # --duration counts from here: waiting for the bus is run time
        self.link = BusLink(config.bus, self.core.gate.can_filters())
        self.link.start()
        bus_name = f"{config.bus.interface}:{config.bus.channel}"
        if not self._wait_for_bus(started) and not self._should_end(started):
            log.warning(
                "bus %s not open after %.0f s; running anyway",
                bus_name,
                config.loop.startup_timeout_s,
            )
        if not self._should_end(started):
            self.notifier.ready(f"running on {bus_name}")
            log.info("gateway running on %s, loop %.0f Hz", bus_name, config.loop.rate_hz)
        period = 1.0 / config.loop.rate_hz
        if config.loop.timer_slack_ns and not set_timer_slack(config.loop.timer_slack_ns):
            log.info("timer slack left at the kernel's default (prctl not available)")
        self.scheduler = scheduler = DeadlineScheduler(period)
        wall_offset = time.time() - time.monotonic()
        next_stats = (
            started + config.loop.stats_interval_s if config.loop.stats_interval_s else None
        )
        next_save = started + config.state.save_interval_s
        next_status = started
        stop = self.stop_requested
        end_s = math.inf if self.max_runtime_s is None else started + self.max_runtime_s
        try:
            while not stop.is_set():
                now = scheduler.wait(stop.is_set)
                if stop.is_set() or now >= end_s:  # end_s: max_runtime_s after the start
                    break
                wall = time.time()
                if abs(wall - (wall_offset + now)) > CLOCK_STEP_TOLERANCE_S:
                    log.warning("wall clock stepped by %.3f s", wall - (wall_offset + now))
                    wall_offset = wall - now
                    self.core.restart_outputs()  # the step is not time the loop ran late
                # The tick's time is its deadline on the loop's grid, not the moment it woke:
                # the outputs keep their cycle through the loop's jitter (a tick woken early in
                # its period does not miss its output), and the core sees the grid replay sees.
                self._tick(wall_offset + scheduler.deadline_s)
                self.watchdog.tick(now)
                if self._reload_requested:
                    self._reload_requested = False
                    self.reload()
                    scheduler = self.scheduler or scheduler  # a new loop rate: a new scheduler
                if next_stats is not None and now >= next_stats:
                    next_stats = now + self.config.loop.stats_interval_s
                    log.info("%s", self.stats_line())
                    self.notifier.status(self.stats_line())
                if now >= next_status:
                    next_status = now + self.config.state.status_interval_s
                    self._write_status(ServiceState.RUNNING, now)
                if now >= next_save:
                    next_save = now + self.config.state.save_interval_s
                    self.save_state()
        finally:
            self.notifier.stopping("stopping")
            self.save_state()
            final = self.stats_line()  # before the link closes: it would always say bus=DOWN
            self.final_stats = final
            self.link.stop()
            self._write_status(ServiceState.STOPPING, time.monotonic(), final)
            log.info("stopped: %s", final)
            self.notifier.close()
        return 0

    def _should_end(self, started_s: float) -> bool:
        """A stop was requested (SIGTERM, SIGINT) or ``max_runtime_s`` since ``started_s`` is up."""
        if self.stop_requested.is_set():
            return True
        limit = self.max_runtime_s
        return limit is not None and time.monotonic() - started_s >= limit

    def _wait_for_bus(self, started_s: float) -> bool:
        """Wait until the bus has opened once: True; False after ``startup_timeout_s``, or at
        once on a stop request or the end of ``max_runtime_s``. Waits in short slices: a signal
        handler runs during a wait, but a single long wait would resume after it."""
        until = started_s + self.config.loop.startup_timeout_s
        assert self.link is not None
        while not self._should_end(started_s):
            remaining = until - time.monotonic()
            if remaining <= 0:
                return False
            if self.link.wait_open(min(remaining, STOP_POLL_S)):
                return True
        return False

    def _tick(self, t_s: float) -> None:
        assert self.link is not None and self.scheduler is not None
        core = self.core
        for frame in self.link.drain():
            core.on_frame(frame)
        for msg in core.tick(t_s, self.link.healthy):
            self.link.send(msg)

    # -- reload, state, status ------------------------------------------------------------------
    def reload(self) -> bool:
        """Re-read the config file; keep the running config if the new one is broken."""
        if self.config_path is None:
            log.warning("SIGHUP: no config file to reload (running on built-in defaults)")
            return False
        self.notifier.reloading(status="reloading config")
        try:
            new = load_gateway_config(self.config_path)
            if self.bus_override:
                new = new.with_bus(self.bus_override)
            new = apply_vehicle_flags(new, *self.vehicle_flags)
            core = build_core(new)
        except RoadestError as exc:
            log.error("config reload rejected, keeping the running config: %s", exc)
            self.notifier.ready("config reload rejected; running on the previous config")
            return False
        # the estimate goes on; counters stay totals since start
        if isinstance(core, GatewayCore) and isinstance(self.core, GatewayCore):
            core.carry_over(self.core)
        elif isinstance(core, VehicleCore) and isinstance(self.core, VehicleCore):
            core.carry_over(self.core)
        else:
            log.warning(
                "config reload switches between one-wheel and vehicle inputs: "
                "the estimate and the counters start over"
            )
        old_bus = self.config.bus
        self.core, self.config = core, new
        assert self.link is not None
        if new.bus != old_bus or core.gate.can_filters() != self.link.can_filters:
            self.link.stop()
            self.link = BusLink(new.bus, core.gate.can_filters())
            self.link.start()
        if self.scheduler is not None and new.loop.rate_hz != 1.0 / self.scheduler.period_s:
            self.scheduler = DeadlineScheduler(1.0 / new.loop.rate_hz)
        _freeze_startup_objects(collect=True)
        log.info("config reloaded from %s", self.config_path)
        self.notifier.ready("config reloaded")
        return True

    def save_state(self) -> None:
        path = self.config.state_file()
        snapshot = self.core.snapshot()
        if path is None or snapshot is None:
            return
        try:
            save_state(path, snapshot, time.time())
        except (OSError, ValueError) as exc:
            log.warning("cannot save state to %s: %s", path, exc)

    def _write_status(self, state: ServiceState, now: float, line: str | None = None) -> None:
        """Rewrite the status file with ``line`` (default: the stats line now)."""
        if not self._status_file_ok:
            return
        path = self.config.status_file()
        text = line if line is not None else self.stats_line()
        status = ServiceStatus(state, now, time.time(), os.getpid(), text)
        try:
            write_status(path, status)
        except OSError as exc:
            self._status_file_ok = False  # e.g. /run not writable outside systemd: stop trying
            log.info("no status file (%s: %s); health checks unavailable", path, exc)

    def stats_line(self) -> str:
        stats = self.core.stats()
        est = self.core.last
        link = self.link
        lateness = self.scheduler.stats.summary() if self.scheduler else None
        rejected = ",".join(f"{r}={n}" for r, n in stats.rejections.items()) or "none"
        # consistency-monitor onsets by check (estimators/consistency.py)
        inconsistent = ",".join(f"{c}={n}" for c, n in stats.inconsistencies.items()) or "none"
        parts = [
            f"status={est.status.name if est else 'STARTING'}",
            f"theta={est.theta:.3f}" if est else "theta=-",
            f"theta_std={est.theta_std:.3f}" if est else "theta_std=-",
            f"accepted={stats.accepted}",
            f"ignored={stats.ignored}",
            f"rejected={rejected}",
            f"inconsistent={inconsistent}",
            f"estimates={stats.estimates_sent}",
            f"skipped={stats.estimates_skipped}",
        ]
        if link is not None:
            c = link.counters
            dropped = link.kernel_dropped()  # by the kernel, its socket queue full
            parts += [
                f"bus={'up' if link.healthy else 'DOWN'}",
                f"rx={c.received}",
                f"overflow={c.overflow}",
                f"rx_dropped={'-' if dropped is None else dropped}",
                f"tx={c.sent}",
                f"tx_errors={c.send_errors}",
                f"reopens={max(c.opens - 1, 0)}",
            ]
        if lateness is not None:
            parts += [
                f"overruns={lateness.overruns}",
                f"late_p99={lateness.p99_s * 1e6:.0f}us",
                f"late_max={lateness.max_s * 1e6:.0f}us",
            ]
        return " ".join(parts)


def _freeze_startup_objects(collect: bool = False) -> None:
    """Move every object alive (the DBC, the config, numpy, the estimator's tables) into the
    collector's permanent generation (``gc.freeze``, which costs nothing): the loop's full
    collections then traverse only what it allocated since, instead of stalling a tick for tens
    of milliseconds over the start-up's tens of thousands of objects (issue 16, item 7:
    ``benchmarks/live_parts.py --no-freeze``). At start-up nothing is collected first (the
    daemon's start leaves no cyclic garbage, and a collection in a large process could take
    seconds); after a reload (``collect``) the frozen objects are thawed and collected once, so
    that the replaced config's cycles are released."""
    if collect:
        gc.unfreeze()
        gc.collect()
    gc.freeze()


def config_for(args_config: str | None, bus: str | None) -> tuple[GatewayConfig, Path | None]:
    """The config to run: the file given, else ``configs/gateway.yaml``; ``--bus`` applied."""
    from roadest_can.gateway.config import default_config_path

    path = Path(args_config) if args_config else default_config_path()
    config = load_gateway_config(path)
    if bus:
        config = config.with_bus(bus)
    return config, path


def apply_vehicle_flags(
    config: GatewayConfig, vehicle: str | None, signal_map: str | None
) -> GatewayConfig:
    """``--vehicle`` and ``--signal-map`` over ``vehicle`` and ``inputs.signal_map``."""
    if vehicle:
        config = config.with_vehicle(vehicle)
    if signal_map:
        config = config.with_signal_map(signal_map)
    return config
