"""Eq. 7 and its constraints on raw metrics, the scenario aggregates, how candidates rank (penalty or feasibility)."""

import numpy as np

from fpid.names import DIVERGED, EU, ITAE, METRIC_COLUMNS, OS, SR, SR_SOFT, STABLE, TS, TV
from fpid.settings.fitness import FitnessSettings

FEASIBILITY_EPSILON = 1e-12
UNSTABLE_VIOLATION = 1.0  # constraint violation of a response that is not stable (unsettled or oscillating)
SATURATION_COLUMN = {"samples": SR, "soft": SR_SOFT}  # fitness.saturation_measure -> its raw-metric column


def aggregate(values: np.ndarray, mode: str, alpha: float = 0.2) -> np.ndarray:
    """Per row of values (n, S): the mean, the worst (largest), or CVaR, the mean over the worst alpha share.

    CVaR weighs the floor(alpha S) largest values fully and the next one by the remaining fraction
    (Rockafellar and Uryasev's discrete form), so alpha = 1 is the mean and alpha <= 1 / S the worst.
    """
    values = np.asarray(values, dtype=float)
    if mode == "mean":
        return values.mean(axis=1)
    if mode == "worst":
        return values.max(axis=1)
    ordered = -np.sort(-values, axis=1)
    share = alpha * values.shape[1]
    weights = np.clip(share - np.arange(values.shape[1]), 0.0, 1.0)
    return ordered @ weights / weights.sum()


def condition_scores(fitness: FitnessSettings, raw: np.ndarray, base: np.ndarray) -> tuple:
    """Eq. 7 objective, violation and divergence (n,) of raw metrics (n, 9) against the baseline's there (9,).

    Sr (its term, the baseline's and the cap) is fitness.saturation_measure's: the count, or Sr_soft.
    """
    w = fitness.weights
    saturation = SATURATION_COLUMN[fitness.saturation_measure]
    settling_scale = fitness.settling_time_scale or base[TS]
    violation = np.maximum(0.0, raw[:, EU] / base[EU] - 1.0 - fitness.energy_tolerance)
    if fitness.saturation_tolerance is not None:
        violation += np.maximum(0.0, raw[:, saturation] - base[saturation] - fitness.saturation_tolerance)
    violation[violation < FEASIBILITY_EPSILON] = 0.0
    violation += np.where(raw[:, STABLE] > 0, 0.0, UNSTABLE_VIOLATION)
    objective = (
        w["itae"] * raw[:, ITAE] / base[ITAE]
        + w["energy"] * raw[:, EU] / base[EU]
        + w["overshoot"] * np.maximum(0.0, raw[:, OS] - fitness.overshoot_tolerance)
        + w["settling_time"] * raw[:, TS] / settling_scale
        + w["saturation"] * raw[:, saturation]
    )
    return objective, violation, raw[:, DIVERGED] > 0


def scores(fitness: FitnessSettings, raw: np.ndarray, baselines: np.ndarray, scenario_index: tuple) -> dict:
    """J, objective, violation, feasibility and the own condition's metrics of raw metrics (n, conditions, 9).

    Without scenarios J is the run's own condition's. With them, each scenario is normalised by the baseline
    under it (baselines (conditions, 8)), the objectives are aggregated and the violations summed.
    """
    if scenario_index:
        parts = [condition_scores(fitness, raw[:, c], baselines[c]) for c in scenario_index]
        objective = aggregate(np.column_stack([p[0] for p in parts]), fitness.aggregate, fitness.cvar_alpha)
        violation = np.sum([p[1] for p in parts], axis=0)
        diverged = np.any([p[2] for p in parts], axis=0)
    else:
        objective, violation, diverged = condition_scores(fitness, raw[:, 0], baselines[0])
    cap = fitness.divergence_penalty
    J = np.where(diverged, cap, np.minimum(objective + fitness.penalty * violation, cap))
    objective = np.where(diverged, cap, np.minimum(objective, cap))
    violation = np.where(diverged, cap, violation)
    own = raw[:, 0]
    columns = {name: own[:, index] for index, name in zip((ITAE, TS, OS, EU, SR), METRIC_COLUMNS)}
    columns.update(TV=own[:, TV], stable=own[:, STABLE] > 0)
    if scenario_index:
        columns["scenarios_stable"] = np.mean(raw[:, list(scenario_index), STABLE] > 0, axis=1)
    columns.update(J=J, violation=violation, feasible=violation == 0.0, objective=objective)
    if fitness.saturation_measure == "soft":  # only then: a samples run's history is as it always was
        columns["Sr_soft"] = own[:, SR_SOFT]
    return columns


def multi_objective_constraints(fitness: FitnessSettings, scored, base: np.ndarray) -> np.ndarray:
    """G <= 0 (n, 3) of a multi-objective run: overshoot over its tolerance, saturation over its limit, not stable.

    base: the baseline's raw metrics in the run's own condition (9,); Sr is fitness.saturation_measure's.
    """
    overshoot = np.asarray(scored["OS"]) - fitness.overshoot_tolerance
    column = SATURATION_COLUMN[fitness.saturation_measure]
    limit = np.inf if fitness.saturation_tolerance is None else base[column] + fitness.saturation_tolerance
    saturation = np.asarray(scored["Sr_soft" if column == SR_SOFT else "Sr"]) - limit
    share = scored["scenarios_stable"] if "scenarios_stable" in scored else scored.get("stable", True)
    unstable = 1.0 - np.broadcast_to(np.asarray(share, dtype=float), overshoot.shape)
    G = np.column_stack([overshoot, np.maximum(saturation, -1.0), unstable])
    return np.where(np.asarray(scored["violation"])[:, None] >= fitness.divergence_penalty,
                    fitness.divergence_penalty, G)


def rank(fitness: np.ndarray, violation: np.ndarray, constraints: str) -> np.ndarray:
    """Order of candidates, best first: by J (penalty), or feasibility first (violation, then J)."""
    if constraints == "penalty":
        return np.argsort(fitness, kind="stable")
    return np.lexsort((fitness, violation))


def better(fitness, violation, best_fitness, best_violation, constraints: str) -> np.ndarray:
    """Mask of candidates that replace the incumbents (penalty J, or feasibility first)."""
    if constraints == "penalty":
        return fitness < best_fitness
    return np.where(violation == best_violation, fitness < best_fitness, violation < best_violation)
