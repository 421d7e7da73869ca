"""Renders ``benchmarks/results.json`` as the table of measured figures in ``docs/``.

    .venv/bin/python benchmarks/report.py benchmarks/results.json docs/results/benchmarks.md

``make bench`` runs it after the benchmarks (``run.py --report``), so the figures in the docs are
the ones of the committed run and never copied by hand; ``tests/bench/test_report.py`` checks that
the committed Markdown is the rendering of the committed JSON. ``docs/performance.md`` explains
what each figure measures and how.
"""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

Section = dict[str, Any]


@dataclass(frozen=True)
class Row:
    """One figure of a section: what it is, the measured value, its baseline and target."""

    label: str
    value: Callable[[Section], str]
    baseline: Callable[[Section], str] = lambda _: ""
    target: str = ""
    met: Callable[[Section], bool | None] = lambda _: None


def _us(x: float) -> str:
    return f"{x:.2f} µs" if x < 10 else f"{x:.1f} µs"


def _pct(x: float) -> str:
    return f"{100 * x:.1f} %"


def _parts(run: dict[str, Any]) -> str:
    """A run's parts (``benchmarks/live_parts.py``) as ``name time`` pairs, µs a tick."""
    return ", ".join(f"{name} {us:.0f}" for name, us in run["parts"]["us_per_tick"].items())


def _step(name: str) -> Row:
    return Row(
        f"{name} step (predict + update)",
        lambda s: _us(s["estimators"][name]["step_us"]),
        lambda s: (
            f"filterpy EKF {_us(s['estimators']['filterpy_ekf']['step_us'])} "
            f"(ratio {s['estimators'][name]['ratio_to_filterpy']:.3f})"
        ),
    )


ROWS: dict[str, list[Row]] = {
    "estimator": [
        Row(
            "PI-EKF step (predict + update)",
            lambda s: _us(s["estimators"]["pi_ekf"]["step_us"]),
            lambda s: (
                f"filterpy EKF, same equations: {_us(s['estimators']['filterpy_ekf']['step_us'])}"
                f" (ratio {s['estimators']['pi_ekf']['ratio_to_filterpy']:.3f})"
            ),
            "≤ 0.2 of filterpy, identical estimates",
            lambda s: s["target_met"],
        ),
        Row(
            "PI-EKF estimates against filterpy",
            lambda s: (
                f"max abs diff θ {s['agreement']['theta_max_abs_diff_vs_filterpy']:.1e}, "
                f"state {s['agreement']['state_max_abs_diff_vs_filterpy']:.1e} over "
                f"{s['agreement']['steps']:.0f} steps"
            ),
        ),
        _step("change_ekf"),
        _step("passivity"),
        _step("augmented_ekf"),
    ],
    "codec": [
        Row(
            "gate, one WheelSpeed (decode, E2E, counter, freshness, range)",
            lambda s: _us(s["gate_wheel_speed_us"]),
            lambda s: (
                f"bare cantools decode {_us(s['cantools_decode_us'])} "
                f"(ratio {s['gate_ratio_to_cantools_decode']:.2f})"
            ),
            "≤ 1.5x cantools decode",
            lambda s: s["target_met"],
        ),
        Row(
            "encode one RoadEstimate (range, encode, counter, CRC)",
            lambda s: _us(s["encode_road_estimate_us"]),
            lambda s: (
                f"bare cantools encode {_us(s['cantools_encode_us'])} "
                f"(ratio {s['encode_ratio_to_cantools_encode']:.2f})"
            ),
        ),
    ],
    "replay": [
        Row(
            "replay of the generated hour, `roadest-can replay`",
            lambda s: (
                f"{s['long_log']['wall_s']:.1f} s for {s['long_log']['duration_s']:.0f} s "
                f"of log ({s['long_log']['frames'] / 1e6:.2f} M frames): "
                f"{s['long_log']['speedup_vs_real_time']:.0f}x real time"
            ),
            target="≤ 36 s (100x real time)",
            met=lambda s: s["long_log"]["target_met"],
        ),
        Row(
            "replay beside the python-can + cantools + filterpy pipeline, same log",
            lambda s: (
                f"{s['side_by_side']['ours_default_s']:.2f} s (default estimator "
                f"{s['side_by_side']['default_estimator']}), PI-EKF "
                f"{s['side_by_side']['ours_pi_ekf_s']:.2f} s"
            ),
            lambda s: (
                f"pipeline {s['side_by_side']['pipeline_s']:.2f} s: "
                f"{s['side_by_side']['speedup_default_vs_pipeline']:.1f}x faster"
            ),
            "≥ 5x the pipeline",
            lambda s: s["side_by_side"]["target_met"],
        ),
        Row(
            "compiled build against its sources interpreted",
            lambda s: (
                f"{s['compiled_vs_interpreted']['compiled_wall_s']:.2f} s "
                f"({s['compiled_vs_interpreted']['compiled_modules']} of "
                f"{s['compiled_vs_interpreted']['of_modules']} modules compiled)"
            ),
            lambda s: (
                f"interpreted {s['compiled_vs_interpreted']['interpreted_wall_s']:.2f} s "
                f"({s['compiled_vs_interpreted']['speedup']:.1f}x)"
            ),
            "byte-identical outputs",
            lambda s: s["compiled_vs_interpreted"]["outputs_identical"],
        ),
        Row(
            "candump reader alone",
            lambda s: f"{s['side_by_side']['reader_ours_us_per_frame']:.2f} µs a frame",
            lambda s: f"can.LogReader {s['side_by_side']['reader_python_can_us_per_frame']:.2f} µs",
        ),
        Row(
            "peak RSS of replay, short log against the hour",
            lambda s: (
                f"{s['memory']['short_max_rss_mb']:.0f} MB / "
                f"{s['memory']['long_max_rss_mb']:.0f} MB"
            ),
            target="flat",
            met=lambda s: s["memory"]["ratio_long_to_short"] <= 1.1,
        ),
    ],
    "live": [
        Row(
            "live, 1 kHz loop, 2 kHz input: CPU share of one core (median run)",
            lambda s: (
                f"{_pct(s['main_runs']['loop']['cpu_share_median'])} (runs "
                + ", ".join(_pct(x) for x in s["main_runs"]["loop"]["cpu_share_each"])
                + ")"
            ),
            lambda s: (
                f"receive thread {_pct(s['main_runs']['thread']['cpu_share_median'])}; "
                f"a loop that only sleeps {_pct(s['idle_1khz_loop']['cpu_share_of_one_core'])}"
            ),
            "≤ 10 %",
            lambda s: s["targets"]["cpu_share <= 0.10 (median run)"],
        ),
        Row(
            "live loop lateness p99 (median run)",
            lambda s: f"{s['main_runs']['loop']['lateness_p99_us_median']:.0f} µs",
            lambda s: f"a loop that only sleeps {s['idle_1khz_loop']['lateness_p99_us']:.0f} µs",
            "< 200 µs",
            lambda s: s["targets"]["lateness p99 < 200 us (median run)"],
        ),
        Row(
            "WheelSpeed to the next RoadEstimate",
            lambda s: (
                f"p50 {s['main']['latency_ms']['speed_to_next_estimate_p50']:.1f} ms, "
                f"p99 {s['main']['latency_ms']['speed_to_next_estimate_p99']:.1f} ms"
            ),
        ),
        Row(
            "input absorbed without a drop (inputs + foreign)",
            lambda s: f"{s['max_total_rate_absorbed_hz']:.0f} frames/s",
            target="> 8 000 frames/s",
            met=lambda s: s["targets"]["absorbed > 8000 frames/s"],
        ),
        Row("native vcan", lambda s: str(s["native_vcan"])),
    ],
    "vehicle": [
        Row(
            "vehicle estimator step (four wheels)",
            lambda s: _us(s["step"]["vehicle_ekf_step_us"]),
            lambda s: (
                f"PI-EKF {_us(s['step']['pi_ekf_step_us'])} in the same run; "
                f"{_pct(s['step']['vehicle_ekf_share_of_a_core_at_80hz'])} of a core at 80 Hz"
            ),
        ),
        Row(
            "replay of a long car log (RAV4 layout, foreign traffic), CPU",
            lambda s: (
                f"{s['replay']['long']['x_real_time_cpu']:.0f}x real time "
                f"({s['replay']['long']['log_s']:.0f} s of {s['replay']['long']['scenario']}, "
                f"{s['replay']['long']['frames_per_s_of_log']:.0f} frames/s of log; start-up "
                "included); without the start-up "
                f"{s['replay']['long']['throughput_x_real_time_cpu']:.0f}x"
            ),
            lambda s: (
                f"start-up {1e3 * s['replay']['long']['start_up_cpu_s']:.0f} ms CPU (the core, "
                "the DBCs); the vehicle estimator alone "
                f"{s['replay']['long']['estimator_alone_x_real_time']:.0f}x "
                f"({_pct(s['replay']['long']['estimator_share_of_replay'])} of the replay); "
                "the whole command "
                f"{s['replay']['long']['log_s'] / s['replay']['long']['command_wall_s']:.0f}x "
                "(wall, the interpreter's start included)"
            ),
            "≥ 500x real time",
            lambda s: s["replay"]["long"]["target_met"],
        ),
        Row(  # results of a run before the long log judged the target
            "replay of a car log (RAV4 layout, foreign traffic), CPU",
            lambda s: None if "long" in s["replay"] else _short_replay(s["replay"]),
            lambda s: (
                f"the whole command {s['replay']['command_x_real_time']:.0f}x; "
                f"compiled {s['replay']['compiled_speedup']:.2f}x its interpreted sources"
            ),
            "≥ 500x real time",
            lambda s: s["replay"]["target_met"],
        ),
        Row(
            "replay of a short car log, CPU",
            lambda s: _short_replay(s["replay"]) if "long" in s["replay"] else None,
            lambda s: (
                f"the whole command {s['replay']['command_x_real_time']:.0f}x; "
                f"compiled {s['replay']['compiled_speedup']:.2f}x its interpreted sources"
            ),
            "byte-identical outputs",
            lambda s: s["replay"]["outputs_identical_compiled_vs_interpreted"],
        ),
        Row(
            "live, vehicle mode, 100 Hz inputs, 100 Hz loop: CPU share of one core (median run)",
            lambda s: (
                f"{_pct(s['live']['cpu_share_loop_100hz_median'])} (runs "
                + ", ".join(_pct(x) for x in s["live"]["cpu_share_loop_100hz_each"])
                + ")"
            ),
            lambda s: f"1 kHz loop {_pct(s['live']['loop_1khz']['cpu_share_of_one_core'])}",
            "≤ 2 %",
            lambda s: s["live"]["target_met"],
        ),
        Row(
            "live, vehicle mode, 100 Hz loop, by part (one run with its parts timed), µs a tick",
            lambda s: _parts(s["live"]["loop_100hz_parts"]),
            lambda s: (
                f"{_pct(s['live']['loop_100hz_parts']['cpu_share_of_one_core'])} in all; "
                f"{_pct(s['live']['cpu_share_parts_run_without_bus_calls'])} without "
                "python-can's receive and send calls"
            ),
        ),
    ],
    "fleet": [
        Row(
            "fleet on Dask: 2 workers against 1",
            lambda s: f"{s['scaling_2_vs_1']:.2f}x ({s['logs']} logs of {s['log_s']:.0f} s)",
            lambda s: (
                f"{s['workers_1']['log_hours_per_wall_minute']:.2f} → "
                f"{s['workers_2']['log_hours_per_wall_minute']:.2f} h of log a minute"
            ),
            "≥ 1.8x",
            lambda s: s["scaling_target_met"],
        ),
        Row(
            "Dask's overhead per log",
            lambda s: (
                f"{s['dask_overhead_per_log_s']:.3f} s "
                f"({_pct(s['dask_overhead_fraction_of_log_replay'])} of a log's replay)"
            ),
            target="< 5 %",
            met=lambda s: s["overhead_target_met"],
        ),
    ],
}


def _short_replay(r: Section) -> str:
    """The short car log's replay; its start-up where the run measured it (since the long log
    judges the target)."""
    start = r.get("start_up_cpu_s")
    start_text = (
        f"; start-up {1e3 * start:.0f} ms of {1e3 * r['replay_cpu_s']:.0f} ms"
        if start is not None
        else ""
    )
    return (
        f"{r['x_real_time_cpu']:.0f}x real time ({r['log_s']:.0f} s of {r['scenario']}, "
        f"{r['frames_per_s_of_log']:.0f} frames/s of log{start_text})"
    )


def _cell(fn: Callable[[Section], Any], section: Section) -> Any:
    try:
        return fn(section)
    except (KeyError, TypeError, IndexError):  # a figure this run did not measure
        return None


def _met(flag: bool | None) -> str:
    return "" if flag is None else ("yes" if flag else "**no**")


#: s, the hour's replay budget, and the least speed-up over the python-can + cantools +
#: filterpy pipeline (issue 12)
HOUR_BUDGET_S = 36.0
PIPELINE_X = 5.0


def _compile_rows(section: Section, sections: dict[str, Section]) -> Iterator[str]:
    """One row a set of compiled modules (``benchmarks/compile_sets.py``): the one-wheel and the
    car replay's CPU, and the hour's replay at the set's ratio to the build as it is (the
    replay section's generated hour times that ratio)."""
    replay = sections.get("replay", {})
    hour_s = replay.get("long_log", {}).get("cpu_s")
    pipeline_x = replay.get("side_by_side", {}).get("speedup_default_vs_pipeline")
    car_s = section.get("car_log_s")
    for label, s in section.get("sets", {}).items():
        ratio = s["ratio_to_as_built"]
        value = f"{s['replay_cpu_s']:.2f} s ({ratio:.2f}x as built)"
        if hour_s is not None:
            value += f"; the hour at that ratio {hour_s * ratio:.1f} s"
        if pipeline_x is not None:
            value += f", {pipeline_x / ratio:.1f}x the pipeline"
        baseline = ""
        if "car_replay_cpu_s" in s:
            baseline = f"car log {s['car_replay_cpu_s']:.2f} s ({s['car_ratio_to_as_built']:.2f}x)"
            if car_s:
                baseline += f", {car_s / s['car_replay_cpu_s']:.0f}x real time"
        met = ""
        if hour_s is not None and pipeline_x is not None:
            met = _met(hour_s * ratio <= HOUR_BUDGET_S and pipeline_x / ratio >= PIPELINE_X)
        yield (
            f"| compiled: {label} ({s['modules']} modules), replay command CPU, "
            f"{section['log_s']:.0f} s one-wheel log | {value} | {baseline} | "
            f"≤ {HOUR_BUDGET_S:.0f} s the hour, ≥ {PIPELINE_X:.0f}x the pipeline | {met} |"
        )


def _rows(results: dict[str, Any]) -> Iterator[str]:
    sections: dict[str, Section] = results.get("sections", {})
    for name, section in sections.items():
        if name == "compile":
            yield from _compile_rows(section, sections)
            continue
        rows = ROWS.get(name)
        if rows is None:  # a section without a curated table: its targets as recorded
            for key, value in section.items():
                if "target" in key and isinstance(value, bool):
                    yield f"| {name}: {key} | | | | {_met(value)} |"
            continue
        for row in rows:
            value = _cell(row.value, section)
            if value is None:
                continue
            baseline = _cell(row.baseline, section) or ""
            yield (
                f"| {row.label} | {value} | {baseline} | {row.target} | "
                f"{_met(_cell(row.met, section))} |"
            )


def _section_runs(results: dict[str, Any]) -> Iterator[str]:
    """The sections measured in a run of their own (``--section``), with that run's load."""
    for name, section in results.get("sections", {}).items():
        machine = section.get("machine") if isinstance(section, dict) else None
        if machine:
            load = machine.get("load_average_1_5_15") or [float("nan")]
            yield (
                f"Section `{name}` was measured in a run of its own "
                f"(`benchmarks/run.py --section {name}`) on {machine.get('cpu_model', '?')}, "
                f"load average {load[0]:.1f} at its start."
            )
            yield ""


def render(results: dict[str, Any], source: str = "benchmarks/results.json") -> str:
    machine = results.get("machine", {})
    versions = ", ".join(f"{k} {v}" for k, v in machine.get("versions", {}).items())
    load = machine.get("load_average_1_5_15") or [float("nan")]
    lines = [
        "# Measured figures (generated)",
        "",
        f"Rendered from `{source}` by `benchmarks/report.py` (`make bench`); do not edit by",
        "hand. What each figure measures and how: [performance.md](../performance.md).",
        "",
        f"Machine: {machine.get('cpu_model', '?')}, {machine.get('cores', '?')} cores, "
        f"Python {machine.get('python', '?')}, {versions}; {machine.get('roadest_can', '')}; "
        f"load average {load[0]:.1f} at the start."
        + (" **Quick run** (small sizes)." if results.get("quick") else ""),
        "",
        "| figure | measured | baseline | target | met |",
        "|---|---|---|---|---|",
        *_rows(results),
        "",
        *_section_runs(results),
    ]
    return "\n".join(lines)


def write(results: dict[str, Any], path: Path, source: str = "benchmarks/results.json") -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(render(results, source), encoding="utf-8")


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("results", type=Path, help="results JSON of benchmarks/run.py")
    parser.add_argument("out", type=Path, help="Markdown to write")
    args = parser.parse_args(argv)
    write(json.loads(args.results.read_text()), args.out, str(args.results))
    return 0


if __name__ == "__main__":
    sys.exit(main())
