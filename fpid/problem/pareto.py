"""Pareto fronts of a multi-objective run: feasibility (G <= 0), non-dominance, hypervolume per batch."""

import numpy as np
import pandas as pd

from fpid.names import PARAMETER_NAMES

REFERENCE = 1.5  # hypervolume reference point: 1.5 x the baseline fuzzy PID in every objective


def normalised(frame: pd.DataFrame, objectives, baseline: dict) -> np.ndarray:
    """Objectives (n, m) divided by the baseline fuzzy PID's values."""
    return np.column_stack([frame[name].to_numpy() / baseline[name] for name in objectives])


def feasible(frame: pd.DataFrame, problem) -> np.ndarray:
    """Mask of rows within every constraint G <= 0."""
    return np.all(problem.constraints(frame) <= 0.0, axis=1)


def nondominated(F: np.ndarray) -> np.ndarray:
    """Indices of the rows of F (minimised) that no other row dominates (pymoo's non-dominated sorting)."""
    from pymoo.util.nds.non_dominated_sorting import NonDominatedSorting

    if len(F) == 0:
        return np.zeros(0, dtype=int)
    return np.sort(NonDominatedSorting().do(F, only_non_dominated_front=True))


def hypervolume(F: np.ndarray) -> float:
    """Hypervolume of normalised points against REFERENCE in every objective (pymoo's HV)."""
    from pymoo.indicators.hv import HV

    inside = F[np.all(F < REFERENCE, axis=1)]
    if len(inside) == 0:
        return 0.0
    return float(HV(ref_point=np.full(F.shape[1], REFERENCE))(inside))


def front(history: pd.DataFrame, problem, objectives) -> pd.DataFrame:
    """Every feasible non-dominated evaluation (duplicates in parameters dropped), sorted by the first objective."""
    candidates = history[feasible(history, problem)].drop_duplicates(list(PARAMETER_NAMES))
    points = candidates.iloc[nondominated(candidates[list(objectives)].to_numpy())]
    return points.sort_values(list(objectives)).reset_index(drop=True)


def hypervolume_by_batch(history: pd.DataFrame, problem, objectives) -> pd.Series:
    """Hypervolume of the feasible front of all evaluations up to each batch, one value per history row."""
    ok = feasible(history, problem)
    F = normalised(history, objectives, problem.baseline_metrics)
    values = {}
    for batch in sorted(history.iteration.unique()):
        upto = ok & (history.iteration.to_numpy() <= batch)
        points = F[upto]
        values[batch] = hypervolume(points[nondominated(points)]) if len(points) else 0.0
    return history.iteration.map(values).astype(float)
