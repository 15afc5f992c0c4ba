"""fpid: constrained tuning of a six-parameter fuzzy PID depth controller (Ding & Jia), in layers, bottom to top.

names, paper    leaves: parameter, metric and trace names; the paper's published numbers
model/          plant, fuzzy layer, the two closed-loop kernels, reference metrics (numpy, scipy, numba)
settings/       typed settings parsed from a composed config, optimizer options, composition, digest
problem/        Problem: conditions, eq. 7 and its constraints, Pareto and robust scoring (one process)
store/          run files: Parquet, MCAP, checkpoints, run.json, run.log, figures, the console table
tuning/         the ask/tell loop, the worker pool, PSO and the optimizer adapters
export/         the tuned controller as embedded C99, checked bit for bit (python -m fpid.export)
export/         the tuned controller as embedded C
app/            the Hydra app (python -m fpid.run), one job, the bench, the sweep glue; nothing imports it
Each layer imports only layers below it (import-linter contracts in pyproject.toml; tests/test_layers.py).
"""

from fpid.lazy import attributes

__all__ = ["Problem", "TuneResult", "compose", "store", "tune"]
__getattr__ = attributes(__name__, {"Problem": "fpid.problem.problem", "TuneResult": "fpid.tuning.loop",
                                    "compose": "fpid.settings.compose", "store": "fpid.store"})


def tune(cfg, **options):
    """One call: the problem of a composed config, tuned by its optimizer (fpid.tuning.tune for the options)."""
    from fpid.problem.problem import Problem
    from fpid.tuning.loop import tune as tune_problem

    return tune_problem(Problem(cfg), **options)
