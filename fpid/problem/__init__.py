"""Problem: a config's tuning problem in one process: conditions, eq. 7, its constraints, Pareto and robust scoring."""

from fpid.lazy import attributes

__all__ = ["Conditions", "Problem", "aggregate", "build_conditions", "check_theta", "rank"]
__getattr__ = attributes(__name__, {
    "Problem": "fpid.problem.problem", "check_theta": "fpid.problem.problem",
    "Conditions": "fpid.problem.conditions", "build_conditions": "fpid.problem.conditions",
    "aggregate": "fpid.problem.fitness", "rank": "fpid.problem.fitness",
})
