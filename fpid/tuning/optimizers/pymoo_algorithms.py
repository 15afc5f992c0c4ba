"""pymoo's DE, GA, CMA-ES and NSGA-II through Algorithm.ask/tell on a box problem whose values we supply."""

import numpy as np

from fpid.tuning.optimizers.base import library_seed

MULTI_OBJECTIVE_CONSTRAINTS = 3  # overshoot, saturation, stability: Problem.constraints


def initial_population(problem, size: int, include_baseline: bool, generator: np.random.Generator) -> np.ndarray:
    """size points uniform in the bounds from our generator, the baseline first when asked for."""
    lower, upper = problem.bounds.T
    X = generator.uniform(lower, upper, (size, lower.size))
    if include_baseline:
        X[0] = np.clip(problem.baseline, lower, upper)
    return X


def build(problem, settings, generator: np.random.Generator):
    """The pymoo algorithm named by settings."""
    o = settings.options
    if settings.name == "de":
        from pymoo.algorithms.soo.nonconvex.de import DE

        return DE(pop_size=o.pop_size, variant=o.variant, CR=o.crossover, F=o.weight,
                  sampling=initial_population(problem, o.pop_size, o.include_baseline, generator))
    if settings.name == "nsga2":
        from pymoo.algorithms.moo.nsga2 import NSGA2

        return NSGA2(pop_size=o.pop_size, eliminate_duplicates=True,
                     sampling=initial_population(problem, o.pop_size, o.include_baseline, generator))
    if settings.name == "ga":
        from pymoo.algorithms.soo.nonconvex.ga import GA

        return GA(pop_size=o.pop_size, eliminate_duplicates=True,
                  sampling=initial_population(problem, o.pop_size, o.include_baseline, generator))
    from pymoo.algorithms.soo.nonconvex.cmaes import CMAES

    lower, upper = problem.bounds.T
    start = np.clip(problem.baseline, lower, upper) if o.include_baseline else (lower + upper) / 2
    return CMAES(x0=start, sigma=o.sigma, pop_size=o.popsize, restarts=o.restarts, incpopsize=2)


class PymooAlgorithm:
    """One pymoo algorithm: ask() its infills, tell() their J (penalty) or objective and violation (G <= 0)."""

    replayable = True

    def __init__(self, problem, settings, generator):
        from pymoo.core.problem import Problem as BoxProblem
        from pymoo.core.termination import NoTermination

        lower, upper = problem.bounds.T
        self.problem = problem
        self.objectives = getattr(settings.options, "objectives", None)
        self.constrained = settings.constraints == "feasibility_first" or self.objectives is not None
        constraints = MULTI_OBJECTIVE_CONSTRAINTS if self.objectives else (1 if self.constrained else 0)
        self.box = BoxProblem(n_var=lower.size, n_obj=len(self.objectives or "J"), n_ieq_constr=constraints,
                              xl=lower, xu=upper)
        self.algorithm = build(problem, settings, generator)
        self.algorithm.setup(self.box, termination=NoTermination(), seed=library_seed(generator), verbose=False)
        self.population = None

    def ask(self) -> np.ndarray:
        """The algorithm's next infills (n, 6); empty once it has stopped by itself."""
        self.population = self.algorithm.ask()
        if self.population is None or len(self.population) == 0:
            return np.empty((0, self.box.n_var))
        return np.array(self.population.get("X"), dtype=float)

    def values(self, scored) -> dict:
        """pymoo's F (and G <= 0) for a scored batch: J, the unpenalised objective with the violation, or metrics."""
        if self.objectives:
            F = np.column_stack([np.asarray(scored[name], dtype=float) for name in self.objectives])
            return {"F": F, "G": self.problem.constraints(scored)}
        if self.constrained:
            return {"F": np.asarray(scored["objective"])[:, None], "G": np.asarray(scored["violation"])[:, None]}
        return {"F": np.asarray(scored["J"])[:, None]}

    def tell(self, scored) -> None:
        """Give the infills their values."""
        from pymoo.core.evaluator import Evaluator
        from pymoo.problems.static import StaticProblem

        static = StaticProblem(self.box, **self.values(scored))
        Evaluator().eval(static, self.population)
        self.algorithm.tell(infills=self.population)
