"""PNG figures of the paper's experiments (matplotlib's Agg canvas; no pyplot global state).

* :func:`plot_theta_panels` - Fig. 4 / 5: true and estimated theta, one panel per estimator;
* :func:`plot_ki_curve` - Fig. 6: optimal K_I against the measurement noise variance R;
* :func:`plot_states` - Fig. 7-9: v, omega, z and theta of one estimator against the truth.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING

from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from roadest_can.estimators.ki_table import KiTable
from roadest_can.experiments.run import EstimateTrace

if TYPE_CHECKING:
    from roadest_can.physics.simulator import SimResult

_DPI = 110
_TRUTH = {"color": "black", "linewidth": 1.2, "label": "true"}
_ESTIMATE = {"color": "tab:blue", "linewidth": 0.8}


def _save(fig: Figure, path: str | Path) -> Path:
    FigureCanvasAgg(fig)
    path = Path(path)
    fig.savefig(path, dpi=_DPI)
    return path


def plot_theta_panels(
    path: str | Path,
    sim: SimResult,
    traces: Mapping[str, EstimateTrace],
    title: str,
) -> Path:
    """One theta panel per entry of ``traces`` (label -> trace), all on the same y scale."""
    fig = Figure(figsize=(8.0, 2.4 * len(traces) + 0.6))
    axes = fig.subplots(len(traces), 1, sharex=True, sharey=True, squeeze=False)[:, 0]
    for ax, (label, trace), letter in zip(axes, traces.items(), "abcdefgh", strict=False):
        ax.plot(trace.t_s, trace.theta_hat, label=f"{label} estimate", **_ESTIMATE)
        ax.plot(sim.t_s, sim.theta, **_TRUTH)
        ax.set_ylabel("theta")
        ax.set_title(f"{letter}) {label}", loc="left", fontsize=9)
        ax.legend(loc="upper left", fontsize=8)
        ax.grid(alpha=0.3)
    axes[-1].set_xlabel("t [s]")
    fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    return _save(fig, path)


def plot_ki_curve(
    path: str | Path, table: KiTable, extra: Sequence[tuple[str, KiTable]] = ()
) -> Path:
    """Fig. 6: tuned K_I (left axis) and the ISE at it (right axis) against R, log-log."""
    fig = Figure(figsize=(7.0, 4.0))
    ax = fig.subplots()
    rs = [p.R for p in table.points]
    ax.loglog(rs, [p.K_I for p in table.points], "o-", color="tab:blue", label=table.estimator)
    for label, other in extra:
        ax.loglog([p.R for p in other.points], [p.K_I for p in other.points], "s--", label=label)
    ax.set_xlabel("measurement noise variance R [(rad/s)^2]")
    ax.set_ylabel(f"optimal K_I [{table.k_i_unit}]", fontsize=8)
    ax.grid(alpha=0.3, which="both")
    ax2 = ax.twinx()
    ax2.loglog(rs, [p.ise_theta for p in table.points], "x:", color="tab:red", label="ISE at K_I")
    ax2.set_ylabel("mean ISE of theta [s]", color="tab:red")
    lines = ax.get_legend_handles_labels()
    lines2 = ax2.get_legend_handles_labels()
    ax.legend(lines[0] + lines2[0], lines[1] + lines2[1], loc="upper right", fontsize=8)
    ax.set_title(
        f"Optimal K_I vs R (scenario {table.scenario}, {len(table.seeds)} seeds)", fontsize=10
    )
    fig.tight_layout()
    return _save(fig, path)


def plot_states(path: str | Path, sim: SimResult, trace: EstimateTrace, title: str) -> Path:
    """Fig. 7-9: a) v, b) omega (with the measurement), c) z, d) theta; truth against estimate."""
    fig = Figure(figsize=(8.0, 9.0))
    axes = fig.subplots(4, 1, sharex=True)
    rows = (
        ("a) vehicle speed v [m/s]", sim.x[:, 0], trace.x_hat[:, 0]),
        ("b) wheel speed omega [rad/s]", sim.x[:, 1], trace.x_hat[:, 1]),
        ("c) bristle deflection z [m]", sim.x[:, 2], trace.x_hat[:, 2]),
        ("d) road condition theta", sim.theta, trace.theta_hat),
    )
    for ax, (label, truth, estimate) in zip(axes, rows, strict=True):
        if label.startswith("b)"):
            ax.plot(sim.t_s, sim.y, color="0.75", linewidth=0.4, label="measured")
        ax.plot(trace.t_s, estimate, label="estimate", **_ESTIMATE)
        ax.plot(sim.t_s, truth, **_TRUTH)
        ax.set_title(label, loc="left", fontsize=9)
        ax.grid(alpha=0.3)
        ax.legend(loc="upper right", fontsize=8)
    axes[-1].set_xlabel("t [s]")
    fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    return _save(fig, path)
