"""Write the experiments' outputs: ``results.json``, ``results.md`` and the PNG figures.

``results.md`` holds the command, the table of records, and the paper's claims checked against the
measurements (:func:`check_claims`): each claim is a measured comparison with its numbers and a
verdict, never a sentence written in advance.
"""

from __future__ import annotations

import json
import math
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

from roadest_can.estimators.ki_table import KiTable
from roadest_can.experiments import figures
from roadest_can.experiments.paper import (
    MISTUNED_FOR,
    PAPER_R,
    Plan,
    RunRecord,
    finite_or_none,
    mistuned_label,
)
from roadest_can.experiments.run import EstimateTrace
from roadest_can.physics.simulator import SimResult

#: a beyond-paper estimator must beat the PI-EKF's theta ISE by at least this fraction
CLEAR_MARGIN = 0.2
#: s, an ISE below this on both sides is a tie (theta unobservable and held at its true value)
TIE_ISE = 1e-9
#: noise-free "similar": theta ISEs within this factor of each other
SIMILAR_FACTOR = 2.0

Traces = dict[int, tuple[SimResult, EstimateTrace]]


@dataclass(frozen=True)
class Claim:
    """One of the paper's claims as a measured comparison."""

    claim: str  #: what the paper says
    measured: str  #: the numbers
    holds: bool | None  #: None: could not be measured (a run is missing or diverged)


def _find(
    records: Sequence[RunRecord], estimator: str, scenario: str, r: float
) -> RunRecord | None:
    for rec in records:
        if rec.estimator == estimator and rec.scenario == scenario and rec.R == r:
            return rec
    return None


def _fmt(value: float | None, digits: int = 4) -> str:
    if value is None or not math.isfinite(value):
        return "n/a"
    return f"{value:.{digits}g}"


def _lower(a: float | None, b: float | None) -> bool | None:
    if a is None or b is None or not (math.isfinite(a) and math.isfinite(b)):
        return None
    return a < b


def check_claims(records: Sequence[RunRecord], beyond: Sequence[str]) -> list[Claim]:
    """The paper's claims (and the beyond-paper goal) as measured comparisons."""
    claims: list[Claim] = []
    pi5, pa5 = (
        _find(records, "pi_ekf", "paper", PAPER_R),
        _find(records, "passivity", "paper", PAPER_R),
    )
    if pi5 and pa5:
        claims.append(Claim(
            "Fig. 5: at R = 0.1 the PI-EKF has a lower theta ISE than the passivity observer",
            f"ISE {_fmt(pi5.ise_theta)} vs {_fmt(pa5.ise_theta)}",
            _lower(pi5.ise_theta, pa5.ise_theta),
        ))  # fmt: skip
        claims.append(Claim(
            "Fig. 5: the PI-EKF's theta estimate is much (here: at least 2x) less noisy",
            f"tail std of the theta error {_fmt(pi5.theta_noise_std)} vs "
            f"{_fmt(pa5.theta_noise_std)}",
            _lower(2.0 * pi5.theta_noise_std, pa5.theta_noise_std),
        ))  # fmt: skip
    pi4, pa4 = _find(records, "pi_ekf", "paper", 0.0), _find(records, "passivity", "paper", 0.0)
    if pi4 and pa4:
        ratio = pi4.ise_theta / pa4.ise_theta if pa4.ise_theta > 0 else math.inf
        claims.append(Claim(
            f"Fig. 4: without noise both estimators are similar (ISE within {SIMILAR_FACTOR:g}x)",
            f"ISE PI-EKF {_fmt(pi4.ise_theta)}, passivity {_fmt(pa4.ise_theta)} "
            f"(ratio {_fmt(ratio, 3)}); settling {_fmt(pi4.settling_time_s, 3)} s vs "
            f"{_fmt(pa4.settling_time_s, 3)} s",
            (1.0 / SIMILAR_FACTOR <= ratio <= SIMILAR_FACTOR) if math.isfinite(ratio) else None,
        ))  # fmt: skip
    hi_r, lo_r = MISTUNED_FOR
    k_hi = _find(records, mistuned_label(hi_r), "paper", PAPER_R)
    k_lo = _find(records, mistuned_label(lo_r), "paper", PAPER_R)
    if pi5 and k_hi:
        claims.append(Claim(
            f"Fig. 8: K_I tuned for R = {hi_r:g} (smaller gain) is less noisy at R = 0.1",
            f"tail std {_fmt(k_hi.theta_noise_std)} vs {_fmt(pi5.theta_noise_std)} (tuned for 0.1)",
            _lower(k_hi.theta_noise_std, pi5.theta_noise_std),
        ))  # fmt: skip
        claims.append(Claim(
            "Fig. 8: ... but slower after the 2 s step",
            f"settling {_fmt(k_hi.settling_time_s, 3)} s ({k_hi.settled}/{k_hi.seeds} seeds "
            f"settled) vs {_fmt(pi5.settling_time_s, 3)} s ({pi5.settled}/{pi5.seeds})",
            _slower(k_hi, pi5),
        ))  # fmt: skip
    if pi5 and k_lo:
        claims.append(Claim(
            f"Fig. 9: K_I tuned for R = {lo_r:g} (larger gain) is noisier at R = 0.1",
            f"tail std {_fmt(k_lo.theta_noise_std)} vs {_fmt(pi5.theta_noise_std)}",
            _lower(pi5.theta_noise_std, k_lo.theta_noise_std),
        ))  # fmt: skip
        claims.append(Claim(
            f"K_I tuned for R = {lo_r:g} has a higher theta ISE at R = 0.1 than K_I tuned for 0.1",
            f"ISE {_fmt(k_lo.ise_theta)} vs {_fmt(pi5.ise_theta)}",
            _lower(pi5.ise_theta, k_lo.ise_theta),
        ))  # fmt: skip
    scenarios = sorted({r.scenario for r in records if r.R == PAPER_R and r.estimator == "pi_ekf"})
    for kind in beyond:
        parts, verdicts = [], []
        for sc in scenarios:
            ref, new = _find(records, "pi_ekf", sc, PAPER_R), _find(records, kind, sc, PAPER_R)
            if ref is None or new is None:
                continue
            if ref.ise_theta < TIE_ISE and new.ise_theta < TIE_ISE:
                parts.append(f"{sc}: both hold theta exactly (ISE < {TIE_ISE:g}), not counted")
                continue
            gain = 1.0 - new.ise_theta / ref.ise_theta if ref.ise_theta > 0 else math.nan
            parts.append(f"{sc}: {_fmt(new.ise_theta)} vs {_fmt(ref.ise_theta)} ({gain:+.0%})")
            verdicts.append(gain >= CLEAR_MARGIN if math.isfinite(gain) else None)
        holds = None if not verdicts or None in verdicts else all(verdicts)
        claims.append(Claim(
            f"Beyond the paper: {kind} beats the PI-EKF's theta ISE at R = 0.1 by at least "
            f"{CLEAR_MARGIN:.0%} on every scenario",
            "; ".join(parts),
            holds,
        ))  # fmt: skip
    return claims


def _slower(a: RunRecord, b: RunRecord) -> bool | None:
    """Is ``a`` slower to settle than ``b``? Never settling counts as slowest."""
    ta = a.settling_time_s if a.settling_time_s is not None else math.inf
    tb = b.settling_time_s if b.settling_time_s is not None else math.inf
    if math.isinf(ta) and math.isinf(tb):
        return None
    return ta > tb


#: a tuned point whose ISE is this many times the median of its neighbours' is flagged
OUTLIER_FACTOR = 3.0


def ki_table_section(table: KiTable) -> list[str]:
    """The K_I table as markdown, with points that break the curve flagged."""
    lines = [
        f"K_I unit: {table.k_i_unit}. Made by `{table.command}`.",
        "",
        "| R | K_I | mean ISE | note |",
        "|---|---|---|---|",
    ]
    pts = table.points
    for i, p in enumerate(pts):
        neighbours = [q.ise_theta for q in pts[max(i - 1, 0) : i + 2] if q is not p]
        note = ""
        if neighbours and p.ise_theta > OUTLIER_FACTOR * float(sorted(neighbours)[0]):
            note = f"outlier: mean ISE {p.ise_theta / min(neighbours):.0f}x the best neighbour's"
        lines.append(f"| {p.R:.4g} | {p.K_I:.4g} | {p.ise_theta:.4g} | {note} |")
    return lines


_COLUMNS = (
    ("estimator", "estimator", None),
    ("scenario", "scenario", None),
    ("R", "R", 3),
    ("K_I", "K_I", 4),
    ("ISE theta", "ise_theta", 4),
    ("+- (seeds)", "ise_theta_std", 2),
    ("RMSE v", "rmse_v", 3),
    ("RMSE z", "rmse_z", 3),
    ("final err", "final_theta_error", 3),
    ("settling s", "settling_time_s", 3),
    ("settled", "settled", None),
    ("theta noise", "theta_noise_std", 3),
)


def _cell(rec: RunRecord, key: str, digits: int | None) -> str:
    value = getattr(rec, key)
    if key == "settled":
        return f"{rec.settled}/{rec.seeds}"
    if digits is None or value is None:
        return "-" if value is None else str(value)
    return _fmt(value, digits)


def records_table(records: Sequence[RunRecord]) -> str:
    head = "| " + " | ".join(c[0] for c in _COLUMNS) + " |"
    rule = "|" + "|".join("---" for _ in _COLUMNS) + "|"
    rows = ["| " + " | ".join(_cell(r, k, d) for _, k, d in _COLUMNS) + " |" for r in records]
    return "\n".join([head, rule, *rows])


def write_json(path: Path, records: Sequence[RunRecord], meta: dict[str, object]) -> Path:
    def clean(rec: RunRecord) -> dict[str, object]:
        return {
            k: finite_or_none(v) if isinstance(v, float) else v for k, v in rec.as_dict().items()
        }

    path.write_text(json.dumps({**meta, "runs": [clean(r) for r in records]}, indent=1) + "\n")
    return path


def write_markdown(
    path: Path,
    records: Sequence[RunRecord],
    claims: Sequence[Claim],
    *,
    command: str,
    seeds: Sequence[int],
    table: KiTable,
    figure_files: Sequence[str],
) -> Path:
    verdict = {True: "**agrees**", False: "**does not agree**", None: "not measurable"}
    lines = [
        "# Results: the paper's experiments and the estimator comparison",
        "",
        f"Made by `{command}`. Generated; do not edit by hand.",
        "",
        f"Noisy runs are averaged over {len(seeds)} noise seeds ({seeds[0]}..{seeds[-1]}, common "
        "to all estimators and disjoint from every seed used for tuning); noiseless "
        "runs are run once. K_I comes from the tuned table "
        f"(`{table.command}`, scenario `{table.scenario}`, {len(table.seeds)} seeds); the filters' "
        "own R is the plant's, except in the noiseless runs (R = 0.001, the smallest tuned).",
        "",
        "Metrics: ISE of theta = integral of (theta - theta_hat)^2 dt over the run; RMSE of v, z; "
        "final theta error = theta_hat - theta at the end; settling = time after the 2 s step from "
        "which |theta_hat - theta| stays within 5 % of the new theta until theta changes again "
        "(4 s), median over the seeds that settled; theta noise = std of the theta error over the "
        "last quarter of the run.",
        "",
        "## The paper's claims, measured",
        "",
        "| claim | measured | verdict |",
        "|---|---|---|",
        *(f"| {c.claim} | {c.measured} | {verdict[c.holds]} |" for c in claims),
        "",
        "## The K_I table (Fig. 6)",
        "",
        *ki_table_section(table),
        "",
        "## All runs",
        "",
        records_table(records),
        "",
        "## Figures",
        "",
        *(f"- [{name}]({name})" for name in figure_files),
        "",
    ]
    path.write_text("\n".join(lines))
    return path


def write_figures(
    out: Path, the_plan: Plan, traces: Traces, table: KiTable, beyond: Sequence[str]
) -> list[str]:
    """Fig. 4-9 plus one theta comparison per scenario; returns the file names."""
    index = {(s.label, s.scenario, s.noise_variance): i for i, s in enumerate(the_plan.specs)}

    def trace(label: str, scenario: str, r: float) -> tuple[SimResult, EstimateTrace] | None:
        i = index.get((label, scenario, r))
        return traces.get(i) if i is not None else None

    written: list[str] = []

    def theta_figure(name: str, scenario: str, r: float, labels: Sequence[str], title: str) -> None:
        found = {lab: trace(lab, scenario, r) for lab in labels}
        present = {lab: t for lab, t in found.items() if t is not None}
        if present:
            sim = next(iter(present.values()))[0]
            figures.plot_theta_panels(out / name, sim, {k: v[1] for k, v in present.items()}, title)
            written.append(name)

    theta_figure(
        "fig4_theta_noiseless.png", "paper", 0.0, ("passivity", "pi_ekf"),
        "Fig. 4: theta without measurement noise",
    )  # fmt: skip
    theta_figure(
        "fig5_theta_R0.1.png", "paper", PAPER_R, ("passivity", "pi_ekf"),
        "Fig. 5: theta with measurement noise R = 0.1",
    )  # fmt: skip
    figures.plot_ki_curve(out / "fig6_ki_vs_R.png", table)
    written.append("fig6_ki_vs_R.png")
    for number, (label, tuned_for) in enumerate(
        (("pi_ekf", PAPER_R), *((mistuned_label(r), r) for r in MISTUNED_FOR)), start=7
    ):
        found = trace(label, "paper", PAPER_R)
        if found is not None:
            name = f"fig{number}_states_KI_for_R{tuned_for:g}.png"
            title = f"Fig. {number}: PI-EKF at R = 0.1, K_I tuned for R = {tuned_for:g}"
            figures.plot_states(out / name, found[0], found[1], title)
            written.append(name)
    labels = ("pi_ekf", "pi_ekf_paper", "passivity", "augmented_ekf", *beyond)
    for scenario in sorted({s.scenario for s in the_plan.specs}):
        theta_figure(
            f"compare_{scenario}.png", scenario, PAPER_R, labels,
            f"theta on {scenario}, R = 0.1, every estimator",
        )  # fmt: skip
    return written
