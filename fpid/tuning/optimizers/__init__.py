"""Optimizers behind one ask/tell shape, chosen by optimizer.name; each library is imported only when used."""

import numpy as np

from fpid.problem.problem import Problem
from fpid.tuning.optimizers.base import Optimizer


def make_optimizer(problem: Problem, generator: np.random.Generator) -> Optimizer:
    """The optimizer of problem.settings.optimizer, seeded from generator."""
    settings = problem.settings.optimizer
    if settings.name == "pso":
        from fpid.tuning.optimizers.swarm import ParticleSwarm as kind
    elif settings.name in ("de", "ga", "cmaes", "nsga2"):
        from fpid.tuning.optimizers.pymoo_algorithms import PymooAlgorithm as kind
    elif settings.name == "de_cma":
        from fpid.tuning.optimizers.de_cma import DeCma as kind
    elif settings.name == "tpe":
        from fpid.tuning.optimizers.optuna_tpe import TreeParzen as kind
    else:
        from fpid.tuning.optimizers.sobol import SobolSearch as kind
    return kind(problem, settings, generator)
