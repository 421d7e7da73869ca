"""Issue 16 item 8, one-wheel model: the gateway's estimate and status under calibration errors.

Each case runs the virtual ECU's frames of a scenario (the true plant, ``configs/vehicle.yaml``)
through the gateway core built from ``configs/gateway.yaml`` (default estimator, the paper wheel's
physical theta range, the chi-square gate and the consistency monitor), exactly as ``roadest-can
replay`` does, with one calibration error at a time: the WheelTorque signal reads ``1 + e`` times
the true torque, or the estimator's wheel inertia ``J`` or normal load ``Fn`` is off by ``e``.
Reported per case, over the RoadEstimate frames (every 10 ms):

* ``ise``: theta ISE (``hold_ise``: holding theta = 1);
* ``ok_share``: the share of the run with status OK;
* ``ok_wrong_class_share``: the share of the run with status OK and the road class
  (:mod:`roadest_can.vehicle.road_class`, the paper's ``mu_s``) not the true one; and
  ``ok_off_by_two_share``: more than one class off;
* ``within_one_class_while_ok``: no OK estimate more than one class off the truth (the
  issue's check: "no road class wrong by more than one step while the status is OK");
* ``cannot_tell_share``: the share with a status that says the estimate is not to be trusted
  (DEGRADED: the consistency monitor or theta on its range limit);
* ``gated``, ``inconsistencies``: the gate's rejections and the monitor's onsets by check.
"""

from __future__ import annotations

import dataclasses
import json
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from roadest_can.ecu.traffic import TrafficConfig, generate
from roadest_can.errors import ConfigError
from roadest_can.estimators.config import (
    ConsistencyChecks,
    EstimatorConfig,
    make_estimator,
    make_monitor,
    physical_theta_bounds,
)
from roadest_can.gateway.assembly import one_wheel_theta_range
from roadest_can.gateway.config import GatewayConfig, load_gateway_config
from roadest_can.gateway.core import GatewayCore
from roadest_can.gateway.inputs import build_gate
from roadest_can.physics.params import VehicleParams, load_vehicle_params
from roadest_can.physics.scenario import load_scenario
from roadest_can.protocol.gate import RejectReason
from roadest_can.protocol.status import Status
from roadest_can.vehicle.road_class import RoadClass, classify_theta

ORDER = list(RoadClass)
GATE_OFF = 1e12  #: a chi-square gate that never rejects
TORQUE_ERRORS = (-0.05, -0.04, -0.02, 0.02, 0.04, 0.05)
PARAM_ERRORS = (-0.10, 0.10)
#: the scenarios of the sweep: the issue's traction run and the paper's braking run
SWEEP_SCENARIOS = ("traction_steps", "paper")
#: correct-data runs on which the gate and the monitor must stay quiet
CORRECT_SCENARIOS = (
    "paper",
    "paper_traction",
    "paper_100hz",
    "ice_patch",
    "coast",
    "brake_to_standstill",
    "traction_steps",
)


@dataclass(frozen=True)
class CaseResult:
    scenario: str
    case: str
    ise: float
    hold_ise: float
    ok_share: float
    ok_wrong_class_share: float
    ok_off_by_two_share: float
    within_one_class_while_ok: bool
    cannot_tell_share: float
    gated: int
    inconsistencies: dict[str, int]
    honest: bool  #: with the range, gate and monitor (False: the gateway before them)
    peak_nis: float  #: the largest NIS of one wheel-speed update (0 when not honest)
    peak_bias: float  #: the largest innovation-mean statistic T (0 when not honest)


def run_case(
    scenario_name: str,
    case: str,
    *,
    torque_scale: float = 1.0,
    params_change: dict[str, float] | None = None,
    gateway_config: str | Path | None = None,
    honest: bool = True,
) -> CaseResult:
    """One scenario through the gateway core with one calibration error (module doc)."""
    scenario = load_scenario(scenario_name)
    truth = load_vehicle_params()
    config = load_gateway_config(gateway_config)
    change: dict[str, Any] = dict(params_change or {})
    core = _one_wheel_core(config, dataclasses.replace(truth, **change), honest)
    frames = generate(scenario, truth, TrafficConfig(torque_scale=torque_scale))
    period_s = 1.0 / config.loop.rate_hz
    tick_s = period_s
    last = None
    ise = hold = duration = ok = wrong_class = off_two = cannot = 0.0
    t_prev: float | None = None
    for frame in frames:
        while tick_s < frame.timestamp:
            core.tick(tick_s)
            tick_s += period_s
        core.on_frame(frame)
        est = core.last
        if est is None or est is last:
            continue
        last = est
        if t_prev is not None:  # each RoadEstimate holds until the next one
            dt = est.t_s - t_prev
            theta = scenario.theta_at(est.t_s)
            ise += (est.theta - theta) ** 2 * dt
            hold += (1.0 - theta) ** 2 * dt
            duration += dt
            if est.status is Status.OK:
                ok += dt
                got = classify_theta(max(est.theta, 1e-6), truth.mu_s)
                want = classify_theta(theta, truth.mu_s)
                steps = abs(ORDER.index(got) - ORDER.index(want))
                wrong_class += dt if steps > 0 else 0.0
                off_two += dt if steps > 1 else 0.0
            elif est.status is Status.DEGRADED:
                cannot += dt
        t_prev = est.t_s
    stats = core.stats()
    return CaseResult(
        scenario=scenario_name,
        case=case,
        ise=ise,
        hold_ise=hold,
        ok_share=ok / duration,
        ok_wrong_class_share=wrong_class / duration,
        ok_off_by_two_share=off_two / duration,
        within_one_class_while_ok=off_two == 0.0,
        cannot_tell_share=cannot / duration,
        gated=stats.rejections.get(RejectReason.INNOVATION.value, 0),
        inconsistencies=stats.inconsistencies,
        honest=honest,
        peak_nis=core.monitor.peak_nis if core.monitor is not None else 0.0,
        peak_bias=core.monitor.peak_bias if core.monitor is not None else 0.0,
    )


def _one_wheel_core(config: GatewayConfig, params: VehicleParams, honest: bool) -> GatewayCore:
    """What :func:`~roadest_can.gateway.assembly.build_core` builds, with ``params``; not
    ``honest``: the gateway before the physical range, the gate and the monitor."""
    source = f"{config.source}: estimator"
    if not isinstance(config.estimator, EstimatorConfig):
        raise ConfigError(config.source, "estimator.kind", "a one-wheel estimator is needed")
    estimator_config = config.estimator
    if honest:
        estimator_config = physical_theta_bounds(
            estimator_config, one_wheel_theta_range(None), source
        )
    else:
        off = ConsistencyChecks(gate_nis=GATE_OFF)
        estimator_config = dataclasses.replace(estimator_config, consistency=off)
    bounds = estimator_config.theta_bounds
    monitor = make_monitor(estimator_config, (bounds[0], bounds[1])) if honest else None
    return GatewayCore(
        build_gate(config.inputs, config.source),
        make_estimator(estimator_config, params),
        params,
        config.outputs,
        monitor=monitor,
    )


def sweep_cases() -> list[tuple[str, float, dict[str, float]]]:
    """(name, torque scale, parameter change) of every case of the sweep."""
    truth = load_vehicle_params()
    cases: list[tuple[str, float, dict[str, float]]] = [("true inputs", 1.0, {})]
    cases += [(f"torque {e:+.0%}", 1.0 + e, {}) for e in TORQUE_ERRORS]
    cases += [(f"J {e:+.0%}", 1.0, {"J": truth.J * (1 + e)}) for e in PARAM_ERRORS]
    cases += [(f"Fn {e:+.0%}", 1.0, {"Fn": truth.Fn * (1 + e)}) for e in PARAM_ERRORS]
    return cases


def run_sweep() -> dict[str, Any]:
    """The whole sweep and the correct-data runs, as a JSON-ready mapping."""
    sweep = [
        run_case(name, case, torque_scale=scale, params_change=change, honest=honest)
        for name in SWEEP_SCENARIOS
        for case, scale, change in sweep_cases()
        for honest in (False, True)
    ]
    correct = [
        run_case(name, "true inputs", honest=honest)
        for name in CORRECT_SCENARIOS
        for honest in (False, True)
    ]
    return {
        "command": "scripts/calibration_sweep.py --one-wheel",
        "gateway_config": "configs/gateway.yaml",
        "sweep": [dataclasses.asdict(r) for r in sweep],
        "correct_data": [dataclasses.asdict(r) for r in correct],
    }


def markdown(result: dict[str, Any]) -> str:
    """The tables of ``docs/results/calibration_sweep.md``."""
    lines = [
        "# One-wheel calibration sweep (issue 16 item 8)",
        "",
        f"Measured by `{result['command']}` (the gateway core of `{result['gateway_config']}` "
        "over the virtual ECU's frames; roadest_can/experiments/calibration.py says what each "
        "column is). Shares are of the whole run.",
        "",
    ]
    head = (
        "| scenario | case | theta ISE (before) | hold theta=1 | OK (before) "
        "| OK, wrong class (before) | OK, 2+ classes off | within one class while OK "
        "| DEGRADED: cannot tell | gated | peak NIS | peak T | monitor onsets |"
    )
    rule = "|" + "---|" * 13

    def row(r: dict[str, Any], b: dict[str, Any]) -> str:
        within = "yes" if r["within_one_class_while_ok"] else "no"
        onsets = ", ".join(f"{k} {v}" for k, v in sorted(r["inconsistencies"].items())) or "-"
        return (
            f"| {r['scenario']} | {r['case']} | {r['ise']:.3f} ({b['ise']:.3f}) "
            f"| {r['hold_ise']:.3f} | {r['ok_share']:.1%} ({b['ok_share']:.1%}) "
            f"| {r['ok_wrong_class_share']:.1%} ({b['ok_wrong_class_share']:.1%}) "
            f"| {r['ok_off_by_two_share']:.1%} | {within} "
            f"| {r['cannot_tell_share']:.1%} | {r['gated']} | {r['peak_nis']:.1f} "
            f"| {r['peak_bias']:.1f} | {onsets} |"
        )

    def rows(runs: list[dict[str, Any]]) -> list[str]:
        before = {(b["scenario"], b["case"]): b for b in runs if not b["honest"]}
        return [row(r, before[r["scenario"], r["case"]]) for r in runs if r["honest"]]

    lines += [
        "(before): the same run through the gateway without the physical theta range, the gate "
        "and the monitor (estimator theta_bounds [0.3, 4]).",
        "",
    ]
    lines += ["## Calibration errors", "", head, rule]
    lines += rows(result["sweep"])
    lines += ["", "## Correct data (gate and monitor should stay quiet)", "", head, rule]
    lines += rows(result["correct_data"])
    return "\n".join(lines) + "\n"


def write_results(result: dict[str, Any], out_dir: Path) -> tuple[Path, Path]:
    out_dir.mkdir(parents=True, exist_ok=True)
    json_path = out_dir / "calibration_sweep.json"
    md_path = out_dir / "calibration_sweep.md"
    json_path.write_text(json.dumps(result, indent=2, sort_keys=True) + "\n")
    md_path.write_text(markdown(result))
    return json_path, md_path
