"""Optimizers behind one ask/tell shape, chosen by optimizer.name; each library is imported only when used."""

import numpy as np


def make_optimizer(problem, generator: np.random.Generator):
    """The optimizer of problem.settings.optimizer, seeded from generator: ask() -> X (n, 6), tell(scored).

    scored: the batch's score columns by name (J, violation, objective, metrics), a dict of arrays or a DataFrame.
    """
    settings = problem.settings.optimizer
    if settings.name == "pso":
        from fpid.optimizers.swarm import ParticleSwarm as kind
    elif settings.name in ("de", "ga", "cmaes", "nsga2"):
        from fpid.optimizers.pymoo_algorithms import PymooAlgorithm as kind
    elif settings.name == "tpe":
        from fpid.optimizers.optuna_tpe import TreeParzen as kind
    else:
        from fpid.optimizers.sobol import SobolSearch as kind
    return kind(problem, settings, generator)


def library_seed(generator: np.random.Generator) -> int:
    """An integer seed for a library that takes one, drawn from our generator."""
    return int(generator.integers(2**31 - 1))
