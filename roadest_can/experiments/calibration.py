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
* ``stayed_in_class_while_ok``: no OK estimate in another class than the truth's;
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
from roadest_can.estimators.config import (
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
TORQUE_ERRORS = (-0.05, -0.04, -0.02, 0.02, 0.04, 0.05)
PARAM_ERRORS = (-0.10, 0.10)
#: the scenarios of the sweep: the issue's traction run and the paper's braking run
SWEEP_SCENARIOS = ("traction_steps", "paper")
#: correct-data runs on which the gate and the monitor must stay quiet
CORRECT_SCENARIOS = (
    "paper", "paper_traction", "paper_100hz", "ice_patch", "coast", "brake_to_standstill",
    "traction_steps",
)  # fmt: skip


@dataclass(frozen=True)
class CaseResult:
    scenario: str
    case: str
    ise: float
    hold_ise: float
    ok_share: float
    ok_wrong_class_share: float
    ok_off_by_two_share: float
    stayed_in_class_while_ok: bool
    cannot_tell_share: float
    gated: int
    inconsistencies: dict[str, int]


def run_case(
    scenario_name: str,
    case: str,
    *,
    torque_scale: float = 1.0,
    params_change: dict[str, float] | None = None,
    gateway_config: str | Path | None = None,
) -> CaseResult:
    """One scenario through the gateway core with one calibration error (module doc)."""
    scenario = load_scenario(scenario_name)
    truth = load_vehicle_params()
    config = load_gateway_config(gateway_config)
    change: dict[str, Any] = dict(params_change or {})
    core = _one_wheel_core(config, dataclasses.replace(truth, **change))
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
        stayed_in_class_while_ok=wrong_class == 0.0,
        cannot_tell_share=cannot / duration,
        gated=stats.rejections.get(RejectReason.INNOVATION.value, 0),
        inconsistencies=stats.inconsistencies,
    )


def _one_wheel_core(config: GatewayConfig, params: VehicleParams) -> GatewayCore:
    """What :func:`~roadest_can.gateway.assembly.build_core` builds, with ``params``."""
    source = f"{config.source}: estimator"
    estimator_config = physical_theta_bounds(
        EstimatorConfig.from_mapping(config.estimator, source), one_wheel_theta_range(None), source
    )
    bounds = estimator_config.theta_bounds
    return GatewayCore(
        build_gate(config.inputs, config.source), make_estimator(estimator_config, params),
        params, config.outputs, monitor=make_monitor(estimator_config, (bounds[0], bounds[1])),
    )  # fmt: skip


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
        run_case(name, case, torque_scale=scale, params_change=change)
        for name in SWEEP_SCENARIOS
        for case, scale, change in sweep_cases()
    ]
    correct = [run_case(name, "true inputs") for name in CORRECT_SCENARIOS]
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
        "| scenario | case | theta ISE | hold theta=1 | OK | OK, wrong class | OK, 2+ classes off "
        "| stayed in class while OK | DEGRADED (cannot tell) | gated | monitor onsets |"
    )
    rule = "|" + "---|" * 11

    def row(r: dict[str, Any]) -> str:
        stayed = "yes" if r["stayed_in_class_while_ok"] else "no"
        onsets = ", ".join(f"{k} {v}" for k, v in sorted(r["inconsistencies"].items())) or "-"
        return (
            f"| {r['scenario']} | {r['case']} | {r['ise']:.3f} | {r['hold_ise']:.3f} "
            f"| {r['ok_share']:.1%} | {r['ok_wrong_class_share']:.1%} "
            f"| {r['ok_off_by_two_share']:.1%} | {stayed} "
            f"| {r['cannot_tell_share']:.1%} | {r['gated']} | {onsets} |"
        )

    lines += ["## Calibration errors", "", head, rule]
    lines += [row(r) for r in result["sweep"]]
    lines += ["", "## Correct data (gate and monitor should stay quiet)", "", head, rule]
    lines += [row(r) for r in result["correct_data"]]
    return "\n".join(lines) + "\n"


def write_results(result: dict[str, Any], out_dir: Path) -> tuple[Path, Path]:
    out_dir.mkdir(parents=True, exist_ok=True)
    json_path = out_dir / "calibration_sweep.json"
    md_path = out_dir / "calibration_sweep.md"
    json_path.write_text(json.dumps(result, indent=2, sort_keys=True) + "\n")
    md_path.write_text(markdown(result))
    return json_path, md_path
