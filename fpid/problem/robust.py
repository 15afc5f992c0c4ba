"""Robust runs: every controller in every tuning scenario, and the price of robustness."""

import numpy as np
import pandas as pd

from fpid.names import METRIC_INDICES, NOMINAL, STABLE
from fpid.problem.problem import Problem


def scenario_table(problem: Problem, names: list[str], raw: np.ndarray) -> pd.DataFrame:
    """One row per controller and fitness scenario from the controllers' raw metrics (n, conditions, 9)."""
    rows = []
    for index, condition in enumerate(problem.scenario_index):
        objective, violation, diverged = problem.condition_scores(raw, condition)
        scenario = problem.settings.fitness.scenarios[index]
        for row, name in enumerate(names):
            values = {metric: raw[row, condition, column] for metric, column in METRIC_INDICES.items()}
            rows.append({"controller": name, "scenario": index, "gain": scenario.get("gain", 0.0),
                         "den_s3": scenario.get("den_s3", 0.0), "den_s2": scenario.get("den_s2", 0.0),
                         "step": scenario.get("step", problem.settings.sim.step), **values,
                         "stable": bool(raw[row, condition, STABLE]), "objective": float(objective[row]),
                         "feasible": bool(violation[row] == 0.0 and not diverged[row])})
    return pd.DataFrame(rows)


def summary(table: pd.DataFrame, nominal_j: dict[str, float]) -> str:
    """Console lines: feasible and stable share over the tuning scenarios, and the price of robustness."""
    lines = []
    for name, group in table.groupby("controller", sort=False):
        good = group.feasible & group.stable
        lines.append(f"  {name:24s} feasible and stable in {good.sum()}/{len(group)} tuning scenarios; "
                     f"worst objective {group.objective.max():.4f}; nominal J {nominal_j[name]:.4f}")
    price = nominal_j["pso_fuzzy_pid"] / nominal_j[NOMINAL] - 1.0
    lines.append(f"price of robustness: the robust controller's nominal J is {price * 100:+.1f} % against the "
                 "nominally tuned one's")
    return "\n".join(lines)
