"""Tuning: the ask/tell loop, the worker pool, the paper's PSO and the adapters over pymoo, pycma, cmaes and Optuna."""

from fpid.lazy import attributes

__all__ = ["Incumbent", "TuneResult", "WorkerError", "WorkerPool", "make_optimizer", "tune"]
__getattr__ = attributes(__name__, {
    "Incumbent": "fpid.tuning.loop", "TuneResult": "fpid.tuning.loop", "tune": "fpid.tuning.loop",
    "WorkerError": "fpid.tuning.pool", "WorkerPool": "fpid.tuning.pool", "make_optimizer": "fpid.tuning.optimizers",
})
