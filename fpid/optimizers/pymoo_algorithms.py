"""pymoo's DE, GA and CMA-ES through Algorithm.ask/tell on a box problem whose values we supply."""

import numpy as np

from fpid.optimizers import library_seed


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
        self.constrained = settings.constraints == "feasibility_first"
        self.box = BoxProblem(n_var=lower.size, n_obj=1, n_ieq_constr=1 if self.constrained else 0, xl=lower, xu=upper)
        self.algorithm = build(problem, settings, generator)
        self.algorithm.setup(self.box, termination=NoTermination(), seed=library_seed(generator), verbose=False)
        self.population = None

    def ask(self) -> np.ndarray:
        """The algorithm's next infills (n, 6); empty once it has stopped by itself."""
        self.population = self.algorithm.ask()
        if self.population is None or len(self.population) == 0:
            return np.empty((0, self.box.n_var))
        return np.array(self.population.get("X"), dtype=float)

    def tell(self, fitness, violation, objective) -> None:
        """Give the infills their values: F = J, or F = the unpenalised objective with G = violation."""
        from pymoo.core.evaluator import Evaluator
        from pymoo.problems.static import StaticProblem

        if self.constrained:
            static = StaticProblem(self.box, F=np.asarray(objective)[:, None], G=np.asarray(violation)[:, None])
        else:
            static = StaticProblem(self.box, F=np.asarray(fitness)[:, None])
        Evaluator().eval(static, self.population)
        self.algorithm.tell(infills=self.population)
