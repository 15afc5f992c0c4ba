"""The whole uncertainty envelope: every controller of a run in every cell of gain x den_s3 x den_s2 x step."""

import itertools

import matplotlib.pyplot as plt
import numpy as np
import pandas as pd

from analysis.common import helper_module, markdown_table, progress, variant
from fpid.names import EU, ITAE, NOMINAL, OS, PARAMETER_NAMES, SR, STABLE, TS
from fpid.problem.problem import Problem
from fpid.settings.compose import nominal_config
from fpid.tuning.pool import WorkerPool

DEVIATIONS = (-0.3, -0.15, 0.0, 0.15, 0.3)
STEPS = (0.5, 1.0, 2.0, 5.0, 10.0)
AXES = ("gain", "den_s3", "den_s2")


def cells(deviations=DEVIATIONS, steps=STEPS) -> list[dict]:
    """Every combination of the three plant deviations and the steps, as fitness scenarios."""
    return [{**dict(zip(AXES, values)), "step": float(step)}
            for step in steps for values in itertools.product(deviations, repeat=len(AXES))]


def envelope_table(cfg, params: pd.DataFrame, deviations=DEVIATIONS, steps=STEPS, workers: int = 2,
                   label: str = "robustness") -> pd.DataFrame:
    """One row per controller and cell: metrics, stable, feasible (against the baseline in that cell), ITAE ratio.

    One kernel batch per step (a bar over them, named by label): each cell's numbers are those of one batch of every
    cell.
    """
    X = params[list(PARAMETER_NAMES)].to_numpy(dtype=float)
    rows = []
    for step in progress(steps, f"{label}: the whole envelope ({len(cells(deviations, steps))} cells)", "step"):
        grid = cells(deviations, [step])
        changes = {"fitness.scenarios": grid, "sim.staircase": [], "workers": workers}
        problem = Problem(variant(nominal_config(cfg), changes))
        with WorkerPool(problem, workers) as pool:
            raw = pool(X)
        for index, condition in enumerate(problem.scenario_index):
            base = problem.condition_baselines[condition]
            _, violation, diverged = problem.condition_scores(raw, condition)
            for row, controller in enumerate(params.controller):
                metrics = raw[row, condition]
                rows.append({"controller": controller, **grid[index], "ITAE": metrics[ITAE], "Ts": metrics[TS],
                             "OS": metrics[OS], "Eu": metrics[EU], "Sr": metrics[SR],
                             "stable": bool(metrics[STABLE]), "feasible": bool(violation[row] == 0.0 and not
                                                                                diverged[row]),
                             "ITAE_ratio": metrics[ITAE] / base[ITAE]})
    return pd.DataFrame(rows)


def nominal_j(cfg, params: pd.DataFrame) -> pd.Series:
    """Each controller's eq. 7 J on the run's own condition only."""
    X = params[list(PARAMETER_NAMES)].to_numpy(dtype=float)
    return pd.Series(Problem(nominal_config(cfg)).evaluate(X).J.to_numpy(), index=params.controller.to_numpy())


def envelope_summary(table: pd.DataFrame, nominal: pd.Series) -> pd.DataFrame:
    """Per controller: share of cells feasible and stable, share stable, worst and mean ITAE (raw and / baseline)."""
    rows = []
    for controller, group in table.groupby("controller", sort=False):
        rows.append({"controller": controller, "cells": len(group),
                     "feasible and stable": float((group.feasible & group.stable).mean()),
                     "stable": float(group.stable.mean()),
                     "worst ITAE": float(group.ITAE.max()), "mean ITAE": float(group.ITAE.mean()),
                     "worst ITAE / baseline": float(group.ITAE_ratio.max()),
                     "mean ITAE / baseline": float(group.ITAE_ratio.mean()), "nominal J": float(nominal[controller])})
    return pd.DataFrame(rows)


RATIO_SPAN = 4.0  # the ratio colours run from 1/4 to 4 (log); beyond, the cell is the end colour and its number says


def envelope_figure(table: pd.DataFrame, labels: dict):
    """Per controller, over gain deviation x step: the share of denominator cells feasible and stable, worst ITAE."""
    from matplotlib.colors import LogNorm

    controllers = list(dict.fromkeys(table.controller))
    ratio_norm = LogNorm(1.0 / RATIO_SPAN, RATIO_SPAN)  # shared by every controller, 1 (the baseline) in the middle
    ticks = [0.25, 0.5, 1.0, 2.0, 4.0]
    figure, axes = plt.subplots(len(controllers), 2, figsize=(11, 2.9 * len(controllers)), squeeze=False)
    for r, controller in enumerate(controllers):
        group = table[table.controller == controller].assign(good=lambda f: f.feasible & f.stable)
        share = group.pivot_table(index="step", columns="gain", values="good", aggfunc="mean")
        worst = group.pivot_table(index="step", columns="gain", values="ITAE_ratio", aggfunc="max")
        panels = [(share, "share of den_s3 x den_s2 cells feasible and stable", "RdYlGn", None, "{:.0%}"),
                  (worst, "worst ITAE / baseline's in the cell", "PuOr_r", ratio_norm, "{:.3g}")]
        for c, (frame, title, cmap, norm, form) in enumerate(panels):
            axis = axes[r, c]
            limits = {"vmin": 0.0, "vmax": 1.0} if norm is None else {"norm": norm}
            values = frame.to_numpy(dtype=float)
            image = axis.imshow(values, cmap=cmap, aspect="auto", origin="lower", **limits)
            for (i, j), value in np.ndenumerate(values):
                shade = image.cmap(image.norm(value))
                dark = 0.299 * shade[0] + 0.587 * shade[1] + 0.114 * shade[2] < 0.5
                axis.text(j, i, form.format(value), ha="center", va="center", fontsize=7,
                          color="white" if dark else "black")
            axis.set_xticks(range(frame.shape[1]), [f"{value * 100:+.0f}" for value in frame.columns])
            axis.set_yticks(range(frame.shape[0]), [f"{value:g}" for value in frame.index])
            axis.set(xlabel="plant gain deviation (%)", ylabel="step (m)",
                     title=f"{labels.get(controller, controller)}: {title}")
            axis.title.set_fontsize(8)
            if norm is None:
                figure.colorbar(image, ax=axis, shrink=0.8, ticks=[0, 0.5, 1], format="{x:.0%}")
            else:
                bar = figure.colorbar(image, ax=axis, shrink=0.8, extend="both", ticks=ticks)
                bar.ax.set_yticklabels([f"{tick:g}" for tick in ticks])
                bar.ax.minorticks_off()
    figure.tight_layout()
    return figure


SHARES = ("feasible and stable", "stable")  # envelope_summary's columns that are shares of the cells


def shown_summary(summary: pd.DataFrame) -> pd.DataFrame:
    """envelope_summary for reading: its shares as percentages of the cells (the table keeps them as fractions)."""
    shown = summary.copy()
    for name in SHARES:
        shown[name] = [f"{value * 100:.1f} %" for value in summary[name]]
    return shown


def envelope_section(summary: pd.DataFrame, deviations, steps) -> str:
    """Markdown: the envelope table, the price of robustness when the run has a nominally tuned twin."""
    spread = ", ".join(f"{value * 100:+g}" for value in deviations)
    lines = ["## The whole envelope", "",
             f"Every cell of gain x den_s3 x den_s2 deviations ({spread} %) x steps "
             f"({', '.join(f'{s:g}' for s in steps)} m), the controllers not re-tuned. Feasible: energy and "
             "saturation within the constraints against the baseline fuzzy PID in the same cell, and stable "
             "(settled by the end, not oscillating over the last "
             "fifth).", "", markdown_table(shown_summary(summary)), ""]
    rows = summary.set_index("controller")
    if NOMINAL in rows.index:
        price = rows.loc["pso_fuzzy_pid", "nominal J"] / rows.loc[NOMINAL, "nominal J"] - 1.0
        lines += [f"Price of robustness: the robustly tuned controller's nominal J is {price * 100:+.1f} % against "
                  f"the nominally tuned one's ({rows.loc['pso_fuzzy_pid', 'nominal J']:.4f} vs "
                  f"{rows.loc[NOMINAL, 'nominal J']:.4f}).", ""]
    lines += ["![envelope](envelope.png)", ""]
    return "\n".join(lines)


if __name__ == "__main__":
    helper_module("analysis.envelope", "analysis.robustness", "the whole-envelope section of analysis.robustness")
