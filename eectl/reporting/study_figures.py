"""The figures of the report's Sect. 5, the studies beyond the paper: the re-planned run on a
plant, the Monte Carlo histogram of the robustness study, the map of a parameter sweep.

Drawn with the conventions of `eectl.reporting.figures` (print size, deterministic SVG).
"""

from __future__ import annotations

import numpy as np
from matplotlib.figure import Figure
from matplotlib.ticker import MaxNLocator

from eectl.reporting.figures import drawn, legend_below, new_figure
from eectl.store.study_results import RobustnessResult, SweepResult


@drawn
def replan_history(history, open_loop_error: float, tolerance: float) -> Figure:
    """The distance to the goal after each stretch of a re-planned run (log scale), beside the
    open-loop plan's miss on the same plant."""
    fig, axes = new_figure(height=3.0)
    ax = axes[0, 0]
    steps = np.arange(1, len(history) + 1)
    errors = [h.error for h in history]
    ax.semilogy(steps, errors, "o-", color="C0", label="re-planned: after each stretch")
    for i, h in enumerate(history, 1):
        ax.annotate(h.after, (i, h.error), textcoords="offset points", xytext=(4, 4), fontsize=7)
    ax.axhline(open_loop_error, color="C3", linestyle="--", label=f"open loop: {open_loop_error:.2g}")
    ax.axhline(tolerance, color="0.4", linestyle=":", label=f"tolerance {tolerance:g}")
    ax.set_xlabel("stretch run (phase 1 or cycle)")
    ax.set_ylabel("|(q - q_d, q')| at its end")
    ax.set_xticks(steps)
    legend_below(fig, ncol=3)
    return fig


@drawn
def robustness_histogram(result: RobustnessResult) -> Figure:
    """The final errors of the Monte Carlo trials (log scale), open loop and re-planned."""
    fig, axes = new_figure(height=3.0)
    ax = axes[0, 0]
    names = {"open_loop": ("open loop", "C3"), "replanned": ("re-planned", "C0")}
    runs = [(key, *names[key]) for key, _ in result.runs]
    values = {k: [getattr(r, k).error for r in result.results if getattr(r, k).error] for k, _, _ in runs}
    every = [v for vs in values.values() for v in vs]
    bins = np.logspace(np.log10(min(every)) - 0.1, np.log10(max(every)) + 0.1, 30) if every else 10
    for key, name, colour in runs:
        ax.hist(values[key], bins=bins, color=colour, alpha=0.6, label=f"{name} ({len(values[key])} trials)")
    ax.axvline(result.tolerance, color="0.4", linestyle=":", label=f"tolerance {result.tolerance:g}")
    ax.set_xscale("log")
    ax.set_xlabel("final |(q - q_d, q')| on the plant")
    ax.set_ylabel("trials")
    ax.yaxis.set_major_locator(MaxNLocator(integer=True))
    ax.set_title(f"{result.trials} plants, parameters times U[{1 - result.perturb:g}, {1 + result.perturb:g}]")
    legend_below(fig, ncol=3)
    return fig


@drawn
def sweep_map(result: SweepResult) -> Figure:
    """The fraction of the configuration grid where (26) holds, per choice of q_b, over the swept
    parameters (a heat map for two, curves for one)."""
    params = result.parameters
    parts = [p.passive for p in result.points[0].partitions]
    fig, axes = new_figure(height=3.0 if len(params) == 1 else 2.8, cols=len(parts) if len(params) == 2 else 1)
    values = np.array(
        [[np.nan if p.condition26 is None else p.condition26 for p in point.partitions] for point in result.points]
    )
    if len(params) == 1:
        ax = axes[0, 0]
        for i, names in enumerate(parts):
            ax.plot(params[0][1], 100 * values[:, i], "o-", label=f"q_b = ({', '.join(names)})")
        ax.set_xlabel(params[0][0])
        ax.set_ylabel("(26) holds [% of the grid]")
        legend_below(fig, ncol=3)
        return fig
    shape = (len(params[0][1]), len(params[1][1]))
    for i, names in enumerate(parts):
        ax = axes[0, i]
        image = ax.pcolormesh(
            params[1][1],
            params[0][1],
            100 * values[:, i].reshape(shape),
            vmin=0,
            vmax=100,
            cmap="viridis",
            shading="nearest",
        )
        ax.set_title(f"q_b = ({', '.join(names)})")
        ax.set_xlabel(params[1][0])
        if i == 0:
            ax.set_ylabel(params[0][0])
    fig.colorbar(image, ax=axes[0, -1], label="(26) holds [% of the grid]")
    return fig
