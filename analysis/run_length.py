"""The run-length view across budgets, as COCO shows it: the share of runs within 1 % and 0.1 % of J* by each budget.

A seed's run at budget B is its shortest run of a budget of at least B, read at its first B evaluations. For an
optimizer whose schedule does not depend on the budget (de, cmaes, de_cma, random) that is its run at B; pso's
inertia schedule does depend on it, so pso is run at each budget of the study.
"""

import matplotlib.pyplot as plt
import numpy as np
import pandas as pd

from analysis.common import helper_module

TARGETS = (1e-2, 1e-3)  # relative gaps to J*: a run reaches J* (1 + gap)


def gap_text(gap: float) -> str:
    """A relative gap as text: 1 %, 0.1 %."""
    return f"{gap * 100:g} %"


def target_label(gap: float) -> str:
    """Column name of the evaluations a run needed to come within gap of J* (NaN: never)."""
    return f"evaluations to within {gap_text(gap)} of J*"


def at_budget(runs: pd.DataFrame, budget: int) -> pd.DataFrame:
    """Each seed's shortest run of budget >= budget (none for a seed without one)."""
    eligible = runs[runs.budget >= budget]
    return eligible.sort_values(["seed", "budget"]).groupby("seed").head(1)


def share(runs: pd.DataFrame, budget: int, gap: float) -> tuple[int, int]:
    """(runs within gap of J* by `budget` evaluations, runs counted at that budget)."""
    chosen = at_budget(runs, budget)
    needed = chosen[target_label(gap)].fillna(np.inf).to_numpy()
    return int((needed <= budget).sum()), len(chosen)


def budget_table(study: pd.DataFrame, budgets) -> pd.DataFrame:
    """One row per optimizer, one column per budget: 'hits within 0.1 % (within 1 %)' of its runs counted there."""
    rows = []
    for name, runs in study.groupby("optimizer", sort=False):
        row = {"optimizer": name}
        for budget in budgets:
            (close, counted), (near, _) = share(runs, budget, 1e-3), share(runs, budget, 1e-2)
            row[f"{budget}"] = f"{close} ({near}) of {counted}" if counted else "—"
        rows.append(row)
    return pd.DataFrame(rows)


def fraction(runs: pd.DataFrame, budget: int, gap: float) -> float:
    """The share of runs within gap of J* by `budget` evaluations (NaN: no run counts there)."""
    hits, counted = share(runs, budget, gap)
    return hits / counted if counted else np.nan


def run_length_figure(problems: list[tuple[str, pd.DataFrame]]):
    """Per problem (a row) and target (a column), each optimizer's share of runs within it against evaluations."""
    figure, axes = plt.subplots(len(problems), len(TARGETS), figsize=(12, 4.2 * len(problems)), sharey=True,
                                squeeze=False, layout="constrained")
    for row, (title, study) in zip(axes, problems):
        grid = np.unique(np.geomspace(10, int(study.budget.max()), 160).round().astype(int))
        for axis, gap in zip(row, TARGETS):
            for index, (name, runs) in enumerate(study.groupby("optimizer", sort=False)):
                axis.step(grid, [fraction(runs, int(x), gap) for x in grid], where="post", color=f"C{index}",
                          label=f"{name} ({runs.seed.nunique()} seeds)")
                budgets = sorted(int(budget) for budget in runs.budget.unique())
                axis.plot(budgets, [fraction(runs, budget, gap) for budget in budgets], "o", color=f"C{index}", ms=4)
            axis.set(xscale="log", xlabel="closed-loop evaluations", ylim=(-0.02, 1.02),
                     title=f"{title}: within {gap_text(gap)} of J*")
            axis.grid(alpha=0.3)
        row[0].set_ylabel("share of runs (dots: the budgets run)")
        row[0].legend(fontsize=8)
    return figure


if __name__ == "__main__":
    helper_module("analysis.run_length", "analysis.optimizers", "the run-length view analysis.optimizers draws")
