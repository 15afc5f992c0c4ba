"""The robustness figures: metrics against plant deviation and against step size, unstable points marked once."""

import matplotlib.pyplot as plt
import numpy as np
import pandas as pd

from analysis.common import helper_module
from fpid.store.figures import STYLES, UNITS

UNSTABLE = "not stable"  # the legend entry of the red crosses


def mark_unstable(axis, x, y, stable) -> None:
    """Red crosses over the points whose response is not stable (one legend entry per axes)."""
    bad = ~np.asarray(stable, dtype=bool)
    if bad.any():
        labelled = UNSTABLE in axis.get_legend_handles_labels()[1]
        axis.scatter(np.asarray(x)[bad], np.asarray(y)[bad], marker="x", s=60, color="red", zorder=5,
                     label=None if labelled else UNSTABLE)


def controller_lines(axis, frame: pd.DataFrame, x: str, metric: str, labels: dict) -> None:
    """One line per controller of metric against column x, each its own style, unstable points crossed."""
    for index, (controller, group) in enumerate(frame.groupby("controller", sort=False)):
        scale = 100.0 if x == "deviation" else 1.0
        axis.plot(group[x] * scale, group[metric], marker="o", ms=4, label=labels.get(controller, controller),
                  **STYLES[index % len(STYLES)])
        mark_unstable(axis, group[x] * scale, group[metric], group.stable)


def figure_legend(figure, axes) -> None:
    """One legend for the whole figure above its panels: every controller and the unstable mark once."""
    entries = {}
    for axis in np.ravel(axes):
        for handle, label in zip(*axis.get_legend_handles_labels()):
            entries.setdefault(label, handle)
    figure.legend(entries.values(), entries.keys(), loc="upper center", ncol=len(entries), fontsize=8,
                  bbox_to_anchor=(0.5, 1.0), frameon=False)


def deviation_figure(table: pd.DataFrame, parameters, step: float, labels: dict):
    """Metrics against deviation at the nominal step, one row per parameter, one line per controller."""
    grid = table[(table.scenario == "grid") & (table.step == step)]
    metrics = ["ITAE", "Ts", "OS", "Eu"]
    figure, axes = plt.subplots(len(parameters), len(metrics), figsize=(13, 2.8 * len(parameters) + 0.6),
                                squeeze=False)
    for r, parameter in enumerate(parameters):
        for c, metric in enumerate(metrics):
            axis = axes[r, c]
            controller_lines(axis, grid[grid.parameter == parameter], "deviation", metric, labels)
            axis.set(xlabel=f"{parameter} deviation (%)")
            axis.set_ylabel(UNITS[metric], fontsize=8)
            axis.grid(alpha=0.3)
    figure_legend(figure, axes)
    figure.suptitle(f"Plant deviations at the {step:g} m step", y=1.0, va="bottom", fontsize=10)
    figure.tight_layout(rect=(0, 0, 1, 0.97))
    return figure


def step_figure(table: pd.DataFrame, labels: dict):
    """Metrics against step size at zero deviation; ITAE on a log axis, OS from 0 (log above 1 %), steps as given."""
    grid = table[(table.scenario == "grid") & (table.deviation == 0.0)]
    grid = grid[grid.parameter == grid.parameter.iloc[0]]
    steps = sorted(grid.step.unique())
    panels = [("ITAE", "log"), ("Ts", "linear"), ("OS", "symlog"), ("Sr", "linear")]
    figure, axes = plt.subplots(1, len(panels), figsize=(14, 3.6))
    for axis, (metric, yscale) in zip(axes, panels):
        controller_lines(axis, grid, "step", metric, labels)
        axis.set_xscale("log")
        axis.set_xticks(steps, [f"{value:g}" for value in steps])
        axis.minorticks_off()
        axis.set_yscale(yscale, **({"linthresh": 0.01} if yscale == "symlog" else {}))
        if metric in ("OS", "Sr"):
            axis.set_ylim(bottom=0.0)  # a fraction: nothing below 0 to show
        axis.set(xlabel="step (m)", ylabel=UNITS[metric])
        axis.grid(alpha=0.3)
    figure_legend(figure, axes)
    figure.tight_layout(rect=(0, 0, 1, 0.9))
    return figure


if __name__ == "__main__":
    helper_module("analysis.robustness_figures", "analysis.robustness", "the figures of analysis.robustness")
