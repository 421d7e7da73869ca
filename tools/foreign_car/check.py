"""Simulate a cycle, replay its log through ``roadest-can replay`` and score the estimates.

The score is computed here from the simulator's own truth (not by ``roadest_can.scoring``):
the output log's RoadEstimate (0x300: status, v_est) and RoadCondition (0x302: road_class)
frames are decoded with cantools from ``dbc/roadest.dbc``; each estimate holds until the next
(at most 0.5 s) and is compared with the latest truth sample before it.
"""

from __future__ import annotations

import bisect
import json
import subprocess
import sys
from dataclasses import asdict, dataclass, field
from pathlib import Path

import cantools
import numpy as np

from foreign_car.bus import CLASS_NAMES, ROADEST_DBC, ROOT, BusWriter, TruthSample
from foreign_car.car import Car, CarParams, Cycle
from foreign_car.tyre import Surface

MAP = ROOT / "configs" / "signal_maps" / "toyota_rav4_2019.yaml"
FDRV_MAP = ROOT / "configs" / "signal_maps" / "toyota_rav4_2019_fdrv.yaml"
OK = 0
MAX_HOLD_S = 0.5


@dataclass
class Estimate:
    t_s: float
    status: int
    road_class: int
    v_m_s: float


@dataclass
class CycleScore:
    """The figures of one run (seconds are time-weighted estimate seconds)."""

    scored_s: float = 0.0
    ok_s: float = 0.0
    right_ok_s: float = 0.0
    within_one_ok_s: float = 0.0
    wrong_by_two_ok_s: float = 0.0  #: OK with a class two or three steps off
    false_low_ok_s: float = 0.0  #: OK with a low-friction class on a dry road
    dry_on_low_ok_s: float = 0.0  #: OK with DRY on a road that is not dry
    low_excited_s: float = 0.0  #: on low friction and excited (the truth's flag)
    #: per low-friction stretch: seconds from the first excitation on it to the first OK
    #: low-friction claim (None: never, NaN-free for JSON), and to the first OK right class
    detect_s: list[float | None] = field(default_factory=list)
    detect_right_s: list[float | None] = field(default_factory=list)
    status_s: dict[str, float] = field(default_factory=dict)
    v_rel_rms: float = 0.0

    @property
    def accuracy_ok(self) -> float | None:
        return self.right_ok_s / self.ok_s if self.ok_s > 0 else None


def simulate(
    cycle: Cycle, surfaces: dict[str, Surface], seed: int, params: CarParams | None = None
) -> BusWriter:
    params = params or CarParams()
    seq = np.random.SeedSequence(seed)
    car_rng, bus_rng = (np.random.default_rng(s) for s in seq.spawn(2))
    bus = BusWriter(params, bus_rng)
    Car(params, surfaces, cycle, car_rng).run(bus.emit)
    return bus


def replay(log: Path, out: Path, signal_map: Path = MAP) -> None:
    """``roadest-can replay LOG --merge`` with the shipped profile and the map."""
    cmd = [sys.executable, "-m", "roadest_can", "replay", str(log), "--out", str(out),
           "--signal-map", str(signal_map), "--vehicle", "compact_suv",
           "--merge", "--quiet"]  # fmt: skip
    subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL)


def project_score(log: Path, out_json: Path) -> dict[str, object]:
    """``roadest-can score`` of the merged log (its ``car`` figures, for comparison)."""
    cmd = [sys.executable, "-m", "roadest_can", "score", str(log), "--json", str(out_json)]
    subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL)
    car = json.loads(out_json.read_text())["car"]
    assert isinstance(car, dict)
    return car


def read_estimates(log: Path) -> list[Estimate]:
    db = cantools.database.load_file(str(ROADEST_DBC))
    est_msg, cond_msg = (
        db.get_message_by_name("RoadEstimate"),
        db.get_message_by_name("RoadCondition"),
    )
    estimates: list[Estimate] = []
    conditions: list[tuple[float, int]] = []
    for line in log.read_text().splitlines():
        stamp, _, frame = line.split()
        ident, data = frame.split("#")
        frame_id = int(ident, 16)
        if frame_id not in (est_msg.frame_id, cond_msg.frame_id):
            continue
        t = float(stamp.strip("()"))
        payload = bytes.fromhex(data)
        if frame_id == est_msg.frame_id:
            v = est_msg.decode(payload, decode_choices=False)
            estimates.append(Estimate(t, int(v["status"]), -1, float(v["v_est"])))
        else:
            v = cond_msg.decode(payload, decode_choices=False)
            conditions.append((t, int(v["road_class"])))
    times = [t for t, _ in conditions]
    for e in estimates:  # the RoadCondition sent with it (same output tick, within 4 ms)
        k = bisect.bisect_left(times, e.t_s - 0.004)
        if k < len(conditions) and abs(conditions[k][0] - e.t_s) <= 0.004:
            e.road_class = conditions[k][1]
    return estimates


STATUS_NAMES = ("OK", "CONVERGING", "LOW_EXCITATION", "DEGRADED", "SENSOR_TIMEOUT", "FAULT")


def score(truth: list[TruthSample], estimates: list[Estimate]) -> CycleScore:
    sc = CycleScore()
    times = [s.t_s for s in truth]
    v_err2 = v_time = 0.0
    for k, e in enumerate(estimates[:-1]):
        i = bisect.bisect_right(times, e.t_s) - 1
        if i < 0 or e.t_s > times[-1]:
            continue
        w = min(estimates[k + 1].t_s - e.t_s, MAX_HOLD_S)
        tr = truth[i]
        sc.scored_s += w
        name = STATUS_NAMES[e.status]
        sc.status_s[name] = sc.status_s.get(name, 0.0) + w
        ok = e.status == OK and e.road_class >= 0
        if ok:
            off = abs(e.road_class - tr.road_class)
            sc.ok_s += w
            sc.right_ok_s += w * (off == 0)
            sc.within_one_ok_s += w * (off <= 1)
            sc.wrong_by_two_ok_s += w * (off >= 2)
            sc.false_low_ok_s += w * (tr.road_class == 0 and e.road_class != 0)
            sc.dry_on_low_ok_s += w * (tr.road_class != 0 and e.road_class == 0)
        if tr.road_class != 0 and tr.excited:
            sc.low_excited_s += w
        if tr.v_m_s > 1.0:
            v_err2 += w * ((e.v_m_s - tr.v_m_s) / tr.v_m_s) ** 2
            v_time += w
    sc.v_rel_rms = (v_err2 / v_time) ** 0.5 if v_time > 0 else 0.0
    sc.detect_s, sc.detect_right_s = _detection(truth, estimates)
    return sc


def _detection(
    truth: list[TruthSample], estimates: list[Estimate]
) -> tuple[list[float | None], list[float | None]]:
    """Per stretch of low friction (front axle), from its first excited truth sample."""
    stretches: list[tuple[float, float, int]] = []  # (first excited t, end t, class)
    start: float | None = None
    excited_at: float | None = None
    for n, s in enumerate(truth + [TruthSample(float("inf"), 0, 1.0, 0.0, False)]):
        if s.road_class != 0 and start is None:
            start, excited_at = s.t_s, None
        if start is not None and s.road_class != 0 and s.excited and excited_at is None:
            excited_at = s.t_s
        if start is not None and s.road_class == 0:
            if excited_at is not None:
                stretches.append((excited_at, truth[n - 1].t_s, truth[n - 1].road_class))
            start = None
    low: list[float | None] = []
    right: list[float | None] = []
    for t0, t1, cls in stretches:
        inside = [e for e in estimates if t0 <= e.t_s <= t1 and e.status == OK]
        first_low = next((e.t_s - t0 for e in inside if e.road_class > 0), None)
        first_right = next((e.t_s - t0 for e in inside if e.road_class == cls), None)
        low.append(first_low)
        right.append(first_right)
    return low, right


def run_case(
    cycle: Cycle,
    surfaces: dict[str, Surface],
    seed: int,
    workdir: Path,
    signal_map: Path = MAP,
    params: CarParams | None = None,
    with_project_score: bool = True,
) -> dict[str, object]:
    """Simulate, replay, score; the figures as a JSON-ready dict."""
    bus = simulate(cycle, surfaces, seed, params)
    log = workdir / f"{cycle.name}.log"
    out = workdir / f"{cycle.name}_est.log"
    bus.write(log)
    replay(log, out, signal_map)
    sc = score(bus.truth, read_estimates(out))
    result: dict[str, object] = {"cycle": cycle.name, "seed": seed, **asdict(sc),
                                 "accuracy_ok": sc.accuracy_ok}  # fmt: skip
    true_s: dict[str, float] = {}
    for a, b in zip(bus.truth, bus.truth[1:], strict=False):
        name = CLASS_NAMES[a.road_class]
        true_s[name] = true_s.get(name, 0.0) + (b.t_s - a.t_s)
    result["true_class_s"] = true_s
    result["excited_s"] = sum(0.01 for s in bus.truth if s.excited)
    if with_project_score:
        result["roadest_score"] = project_score(out, workdir / f"{cycle.name}.json")
    return result
