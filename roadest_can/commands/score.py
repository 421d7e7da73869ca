"""``roadest-can score``: the theta error of the gateway's estimates against the simulated truth.

What it needs: the virtual ECU's truth (``SimTruth``, 0x7F0) and the gateway's estimates
(``RoadEstimate``, 0x300; ``EstimatorStatus``, 0x301 too if present) in one recording or on one
bus. A replay output alone holds only the estimates: write it with ``roadest-can replay IN.log
--merge --out OUT.log`` (the input frames, SimTruth included, are kept), then ``roadest-can score
OUT.log``. Live: ``roadest-can score --bus socketcan:vcan0 --duration S`` while ``roadest-can ecu``
and the gateway run. Theta is scored with :class:`roadest_can.scoring.ThetaScorer` over the time
the truth was on the bus; both kinds of frame are timed by their receive (or log) timestamps, so
the gateway's latency counts as error. Prints one summary line; ``--json OUT`` also writes the
numbers (and the last EstimatorStatus counters).

When the four-wheel virtual ECU's truth is there too (``SimTruthCar`` 0x7F1, ``SimTruthTyre``
0x7F2), a second line gives the car figures of :class:`roadest_can.scoring.CarScorer`: road-class
accuracy while OK, seconds of false low-friction claims on a dry road, seconds of missed low
friction while excited, the delay from each change of the true class to the new class, and the
relative RMS of ``v_est``. The estimate's class is the ``road_class`` of the vehicle estimator's
``RoadCondition`` frame (0x302) sent with it, where there is one, else the class of its ``mu_max``
(:func:`roadest_can.vehicle.road_class.classify_mu`).
"""

from __future__ import annotations

import argparse
import bisect
import itertools
import json
import logging
import math
import signal
import threading
import time
from collections import Counter
from dataclasses import asdict, dataclass, field
from typing import Any

import can

from roadest_can.argtypes import duration_s
from roadest_can.canlog import iter_log
from roadest_can.errors import BusError, ConfigError, FrameError, InputFileError
from roadest_can.frame import Frame
from roadest_can.outfile import AtomicFile, check_outputs
from roadest_can.protocol.codec import STATUS_COUNT_MODULUS, decode_frame
from roadest_can.protocol.dbc import cycle_time_s, frame_id
from roadest_can.protocol.socket_queue import enlarge_receive_queue
from roadest_can.protocol.status import Status
from roadest_can.scoring import CarEstimate, CarScore, CarScorer, CarTruth, Score, ThetaScorer
from roadest_can.vehicle.road_class import classify_mu

log = logging.getLogger(__name__)

SIM_TRUTH_ID = frame_id("SimTruth")
SIM_TRUTH_CAR_ID = frame_id("SimTruthCar")
SIM_TRUTH_TYRE_ID = frame_id("SimTruthTyre")
ROAD_ESTIMATE_ID = frame_id("RoadEstimate")
ESTIMATOR_STATUS_ID = frame_id("EstimatorStatus")
ROAD_CONDITION_ID = frame_id("RoadCondition")
SCORED_IDS = (
    SIM_TRUTH_ID,
    SIM_TRUTH_CAR_ID,
    SIM_TRUTH_TYRE_ID,
    ROAD_ESTIMATE_ID,
    ESTIMATOR_STATUS_ID,
    ROAD_CONDITION_ID,
)
COUNTER_MODULUS = 16  #: the E2E Profile 2 counter of our frames
#: s, a RoadCondition frame belongs to the RoadEstimate within this of it (both are sent each
#: 10 ms output tick)
PAIR_WINDOW_S = 0.004


@dataclass
class ScoreCollector:
    """Decodes the scored frames into a :class:`ThetaScorer`; counts what it could not decode."""

    scorer: ThetaScorer = field(default_factory=ThetaScorer)
    car: CarScorer = field(default_factory=CarScorer)
    car_truth_frames: int = 0
    excited: bool = False  #: the last SimTruthTyre's flag
    #: (t, status OK, class of mu_max, v_est) per RoadEstimate
    car_estimates: list[tuple[float, bool, int, float]] = field(default_factory=list)
    #: (t, road_class) per RoadCondition (the vehicle estimator's class)
    conditions: list[tuple[float, int]] = field(default_factory=list)
    truth_frames: int = 0
    estimate_frames: int = 0
    status_frames: int = 0
    bad_frames: Counter[str] = field(default_factory=Counter)  #: FrameError reason -> count
    estimate_status: Counter[str] = field(default_factory=Counter)  #: RoadEstimate status names
    last_status: dict[str, float] = field(default_factory=dict)  #: last EstimatorStatus signals
    first_truth_s: float | None = None
    last_truth_s: float | None = None
    #: (time, ``overruns``) of each EstimatorStatus: the RoadEstimate cycles the gateway skipped
    #: (an 8-bit count: :meth:`skipped_between` unwraps it)
    status_skips: list[tuple[float, int]] = field(default_factory=list)
    #: s, the gateway's RoadEstimate cycle (the DBC's GenMsgCycleTime): what unwraps ``overruns``
    estimate_period_s: float = field(default_factory=lambda: cycle_time_s("RoadEstimate"))
    #: RoadEstimate frames missing between two received ones, by their E2E counter (lost between
    #: the gateway's send and this receiver: the bus or a full receive queue)
    estimates_lost: int = 0
    _estimate_counter: int | None = None
    _estimate_times: list[float] = field(default_factory=list)

    def add(self, frame: can.Message | Frame) -> None:
        if frame.arbitration_id not in SCORED_IDS or frame.is_extended_id:
            return
        try:
            name, values = decode_frame(frame)  # type: ignore[arg-type]  # same attributes
        except FrameError as exc:
            self.bad_frames[exc.reason] += 1
            return
        t_s = frame.timestamp
        if not math.isfinite(t_s):  # not a time: it cannot be scored
            self.bad_frames["timestamp"] += 1
            return
        if name == "SimTruth":
            self.truth_frames += 1
            self.scorer.add_truth(t_s, values["theta"])
            if self.first_truth_s is None:
                self.first_truth_s = t_s
            self.last_truth_s = t_s if self.last_truth_s is None else max(self.last_truth_s, t_s)
        elif name == "SimTruthTyre":
            self.excited = bool(values["excited"])
        elif name == "SimTruthCar":
            self.car_truth_frames += 1
            truth = CarTruth(int(values["road_class"]), values["v_fine"], self.excited)
            self.car.add_truth(t_s, truth)
        elif name == "RoadEstimate":
            self.estimate_frames += 1
            self._estimate_times.append(t_s)
            self.scorer.add_estimate(t_s, values["theta"])
            counter = int(values["counter"])
            if self._estimate_counter is not None:
                self.estimates_lost += (counter - self._estimate_counter - 1) % COUNTER_MODULUS
            self._estimate_counter = counter
            status = Status(int(values["status"]))
            self.estimate_status[status.name] += 1
            mu_class = classify_mu(values["mu_max"]).value
            self.car_estimates.append((t_s, status is Status.OK, mu_class, values["v_est"]))
        elif name == "RoadCondition":
            self.conditions.append((t_s, int(values["road_class"])))
        else:
            self.status_frames += 1
            self.last_status = {k: float(v) for k, v in values.items() if k != "crc"}
            self.status_skips.append((t_s, int(values["overruns"])))

    def score(self) -> Score:
        """ISE of the estimates while the truth was on the bus (not the gateway's idle tail)."""
        return self.scorer.score(self.first_truth_s, self.last_truth_s)

    def estimates_skipped(self) -> int:
        """RoadEstimate cycles the gateway reported skipped (EstimatorStatus ``overruns``)
        between the first and the last EstimatorStatus while the truth was on the bus."""
        lo = self.first_truth_s if self.first_truth_s is not None else -math.inf
        hi = self.last_truth_s if self.last_truth_s is not None else math.inf
        return self.skipped_between([(t, n) for t, n in self.status_skips if lo <= t <= hi])

    def skipped_between(self, statuses: list[tuple[float, int]]) -> int:
        """The cycles skipped from the first to the last of ``statuses`` ((time, ``overruns``)
        of EstimatorStatus frames in the order received), summed over consecutive pairs.

        ``overruns`` is a free-running count modulo 256, so a pair gives its difference modulo
        256 only. A stall longer than 255 cycles between two status frames (a starved gateway
        sends neither) adds a multiple of 256 that the pair alone cannot tell: it is the one
        that brings the pair's books nearest to balance (docs/gateway.md, the output rule):
        the cycles between the two frames, (t_b - t_a) / period, are the RoadEstimates
        received between them plus those skipped. Right while the books are out by less than
        128 cycles for other reasons (the frames' lateness, RoadEstimates lost on the way)."""
        times = sorted(self._estimate_times)
        total = 0
        for (t_a, n_a), (t_b, n_b) in itertools.pairwise(statuses):
            step = (n_b - n_a) % STATUS_COUNT_MODULUS
            received = bisect.bisect_right(times, t_b) - bisect.bisect_right(times, t_a)
            unexplained = (t_b - t_a) / self.estimate_period_s - received - step
            wraps = max(0, round(unexplained / STATUS_COUNT_MODULUS))
            total += step + wraps * STATUS_COUNT_MODULUS
        return total

    def output_accounting(self) -> dict[str, float]:
        """The gateway's RoadEstimate cycles between its first and last EstimatorStatus seen:
        ``received`` (RoadEstimates after the first status frame, up to the last) and
        ``skipped`` (the status frames' count of skipped cycles over the same span,
        :meth:`skipped_between`). By the gateway's output rule they add up to ``span_s`` /
        period, up to the difference of the two status frames' lateness (docs/gateway.md)."""
        if len(self.status_skips) < 2:
            return {"span_s": 0.0, "received": 0, "skipped": 0}
        first, last = self.status_skips[0][0], self.status_skips[-1][0]
        return {
            "span_s": last - first,
            "received": sum(1 for t in self._estimate_times if first < t <= last),
            "skipped": self.skipped_between(self.status_skips),
        }

    def car_score(self) -> CarScore | None:
        """The car figures, when the four-wheel ECU's truth was seen."""
        if not self.car_truth_frames:
            return None
        self.car.estimates.clear()
        conditions = sorted(self.conditions)
        times = [t for t, _ in conditions]
        for t, ok, mu_class, v_est in self.car_estimates:
            road_class = mu_class
            i = bisect.bisect_left(times, t - PAIR_WINDOW_S)
            if i < len(times) and times[i] <= t + PAIR_WINDOW_S:
                road_class = conditions[i][1]
            self.car.add_estimate(t, CarEstimate(ok, road_class, v_est))
        return self.car.score(self.first_truth_s, self.last_truth_s)

    def report(self, source: str) -> dict[str, Any]:
        score = self.score()
        car = self.car_score()
        return {
            "source": source,
            "score": {k: (v if math.isfinite(v) else None) for k, v in asdict(score).items()},
            "truth_frames": self.truth_frames,
            "estimate_frames": self.estimate_frames,
            "status_frames": self.status_frames,
            "bad_frames": dict(self.bad_frames),
            "estimate_status": dict(self.estimate_status),
            "last_estimator_status": self.last_status,
            "estimates_skipped_by_gateway": self.estimates_skipped(),
            "estimates_lost": self.estimates_lost,
            "output_accounting": self.output_accounting(),
            "car": None
            if car is None
            else _finite({**asdict(car), "worst_delay_s": car.worst_delay_s}),
            "truth_span_s": (
                self.last_truth_s - self.first_truth_s
                if self.first_truth_s is not None and self.last_truth_s is not None
                else 0.0
            ),
        }


def add_subparser(subparsers: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    parser = subparsers.add_parser(
        "score",
        help="theta error of RoadEstimate against SimTruth, live or from a log",
        description=__doc__,
    )
    parser.add_argument("log", nargs="?", metavar="FILE.log", help="score a recording instead")
    parser.add_argument("--bus", default="socketcan:vcan0", help="INTERFACE:CHANNEL to listen on")
    parser.add_argument("--duration", type=duration_s, metavar="S", help="listen at most this long")
    parser.add_argument(
        "--idle",
        type=duration_s,
        metavar="S",
        help="stop once SimTruth has been silent this long (after the first one)",
    )
    parser.add_argument("--json", metavar="OUT", help="also write the report as JSON")
    # python-can's readers' notes on lines they skip: only with -v
    parser.set_defaults(func=run, log_levels={"can": logging.ERROR})


def run(args: argparse.Namespace) -> int:
    collector = ScoreCollector()
    if args.json:
        check_outputs([("--json", args.json)], [("log", args.log)])
    if args.log:
        for frame in iter_log(args.log, SCORED_IDS):
            collector.add(frame)
        source = str(args.log)
        missing = _missing(collector)
        if missing:
            raise InputFileError(args.log, missing)
    else:
        if args.duration is None and args.idle is None:
            raise ConfigError("score", "--duration", "give --duration or --idle for a live bus")
        listen(collector, args.bus, args.duration, args.idle)
        source = args.bus
    report = collector.report(source)
    print(summary_line(report))
    if report["car"] is not None:
        print(car_summary_line(report["car"]))
    if args.json:
        with AtomicFile(args.json) as out:
            out.file.write(json.dumps(report, indent=1) + "\n")
    if not args.log and _missing(collector):
        log.warning("%s", _missing(collector))
    return 0 if collector.score().estimates >= 2 else 1


def _missing(collector: ScoreCollector) -> str:
    """What the recording lacks for a score (empty when it has both kinds of frame)."""
    if collector.truth_frames == 0:
        return (
            f"no SimTruth frames (0x{SIM_TRUTH_ID:X}) to score against "
            f"({collector.estimate_frames} RoadEstimate): record the virtual ECU's frames with "
            "the estimates, e.g. "
            "'roadest-can replay IN.log --merge --out OUT.log', which keeps the input"
        )
    if collector.estimate_frames < 2:
        return (
            f"{collector.estimate_frames} RoadEstimate frames (0x{ROAD_ESTIMATE_ID:X}), need at "
            "least 2: run the gateway on the log first "
            "('roadest-can replay IN.log --merge --out OUT.log')"
        )
    return ""


#: frames of socket receive queue asked for on SocketCAN (the kernel's default holds a few
#: hundred: a scorer starved of CPU for a second would lose RoadEstimates it could have read)
RECEIVE_QUEUE_FRAMES = 4096


def listen(
    collector: ScoreCollector, bus_spec: str, duration_s: float | None, idle_s: float | None
) -> None:
    """Collect from ``bus_spec`` until ``duration_s`` passed, SIGTERM/SIGINT, or ``idle_s``."""
    interface, sep, channel = bus_spec.partition(":")
    if not sep or not interface or not channel:
        raise ConfigError("--bus", bus_spec, "expected INTERFACE:CHANNEL, e.g. socketcan:vcan0")
    filters = [{"can_id": i, "can_mask": 0x7FF, "extended": False} for i in SCORED_IDS]
    try:
        bus = can.Bus(interface=interface, channel=channel, can_filters=filters)
    except (can.CanError, OSError, ValueError) as exc:
        raise BusError(f"cannot open {bus_spec}: {exc}") from None
    enlarge_receive_queue(bus, RECEIVE_QUEUE_FRAMES)
    stop = threading.Event()
    signal.signal(signal.SIGTERM, lambda *_: stop.set())
    signal.signal(signal.SIGINT, lambda *_: stop.set())
    started = time.monotonic()
    last_truth_at: float | None = None
    log.info("scoring on %s", bus_spec)
    try:
        while not stop.is_set():
            now = time.monotonic()
            if duration_s is not None and now - started >= duration_s:
                break
            if idle_s is not None and last_truth_at is not None and now - last_truth_at > idle_s:
                break
            try:
                msg = bus.recv(timeout=0.1)
            except can.CanOperationError as exc:  # e.g. the link went down: keep listening
                log.warning("receive failed: %s", exc)
                stop.wait(0.1)
                continue
            if msg is None:
                continue
            truth_before = collector.truth_frames
            collector.add(msg)
            if collector.truth_frames != truth_before:
                last_truth_at = time.monotonic()
    finally:
        bus.shutdown()


def _finite(values: dict[str, Any]) -> dict[str, Any]:
    """NaN as None (JSON has no NaN)."""
    return {
        k: (None if isinstance(v, float) and not math.isfinite(v) else v) for k, v in values.items()
    }


def car_summary_line(car: dict[str, Any]) -> str:
    def pct(value: float | None) -> str:
        return "n/a" if value is None else f"{100.0 * value:.1f} %"

    delays = car["change_delays_s"]
    delay_text = ", ".join("never" if d is None else f"{d:.2f}" for d in delays) or "no change"
    return (
        f"car: road class right {pct(car['class_accuracy_ok'])} of {car['ok_s']:.1f} s OK "
        f"(within one class {pct(car['within_one_class_ok'])}; {car['scored_s']:.1f} s scored); "
        f"false low friction on dry {car['false_low_friction_s']:.2f} s; missed low friction "
        f"{car['missed_low_friction_s']:.2f} s of {car['low_friction_excited_s']:.2f} s excited; "
        f"delay to the new class [{delay_text}] s; v_est relative RMS "
        f"{pct(car['v_est_rel_rms'])}"
    )


def summary_line(report: dict[str, Any]) -> str:
    score = report["score"]

    def fmt(value: float | None) -> str:
        return "nan" if value is None else f"{value:.4f}"

    return (
        f"theta ISE {fmt(score['ise_theta'])} s, RMS error {fmt(score['rms_theta_error'])}, "
        f"final error {fmt(score['final_theta_error'])} over {score['estimates']} estimates "
        f"({score['duration_s']:.1f} s); {report['truth_frames']} SimTruth, "
        f"{report['estimate_frames']} RoadEstimate, {report['status_frames']} EstimatorStatus, "
        f"bad {sum(report['bad_frames'].values())}; RoadEstimate cycles skipped by the gateway "
        f"{report['estimates_skipped_by_gateway']}, lost on the way {report['estimates_lost']}"
    )
