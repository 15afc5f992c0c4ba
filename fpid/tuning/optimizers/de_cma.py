"""DE then CMA-ES hops: pymoo's DE over the box, then repeated local CMA-ES runs from the best point so far.

The global phase is the project's `de` (pymoo's DE, the baseline in its first population) for a fixed number
of evaluations. Then each hop is one `cmaes.CMA` (the CMA-ES library Optuna's CmaEsSampler runs on) in
the unit box of the bounds, started at the best point found so far with the next initial step of a cycle
(default 0.1, 0.03, 0.2, 0.01 of each range), for at most `hop_evaluations` or until the library stops it
(`should_stop`). One ask is one DE generation or one CMA-ES generation. Nothing depends on the budget, so a
long run read at a shorter budget is the shorter run.

The hop's CMA-ES runs without bounds in pycma's BoundTransform genotype space, and each generation is
mapped into the box with pycma's own BoundTransform arithmetic, all candidates in one call (the same points
as pycma's per-candidate BoundTransform, tests/test_de_cma.py). `cmaes` rather than pycma for the hops: a
generation's ask and tell take about a third of pycma's time and a hop starts in 0.1 ms instead of 2 ms,
which brings the optimizer's own time to 9.6 % of the closed loops' at the median batch (11 % over a whole
run, where pymoo's DE generations weigh in; README, "The optimum every time").
Each hop's seed is drawn from the run's generator; `cmaes` draws its deviates from a RandomState so seeded.
"""

from types import SimpleNamespace

import numpy as np

from fpid.settings.options import PopulationOptions
from fpid.tuning.optimizers.pymoo_algorithms import PymooAlgorithm


class DeCma:
    """ask(): the next DE generation, then the current hop's next CMA-ES generation; tell(scored) with their J."""

    replayable = True

    def __init__(self, problem, settings, generator: np.random.Generator):
        import cma
        import cmaes
        from cma.transformations import BoxConstraintsLinQuadTransformation

        o = settings.options
        self.options = o
        population = PopulationOptions(o.pop_size, o.include_baseline, o.variant, o.crossover, o.weight)
        de = SimpleNamespace(name="de", constraints="penalty", budget=settings.budget, options=population)
        self.de = PymooAlgorithm(problem, de, generator)
        self.seeds = np.random.default_rng(generator.integers(2**63))  # each hop's seed
        self.lower, self.upper = problem.bounds.T
        self.span = self.upper - self.lower
        self.cmaes = cmaes
        self.into_box = BoxConstraintsLinQuadTransformation([[0.0, 1.0]])  # pycma's BoundTransform arithmetic
        self.into_box.initialize(o.hop_popsize * self.lower.size)  # a whole generation, flattened, in one call
        self.from_box = cma.BoundTransform([0.0, 1.0])
        self.told = 0  # evaluations told
        with np.errstate(divide="ignore", invalid="ignore"):  # a fixed parameter (lo = hi) sits at 0
            start = np.where(self.span > 0, (np.clip(problem.baseline, self.lower, self.upper) - self.lower)
                             / self.span, 0.0)
        self.best_J, self.best_unit = np.inf, start  # best J so far (the earlier on a tie), in unit coordinates
        self.hops = 0  # hops started
        self.strategy = None  # the current hop's CMA-ES
        self.generations = 0  # of the current hop
        self.unit = None  # the asked batch in unit coordinates
        self.genotypes = None  # the asked CMA-ES generation (n, 6), as the library sampled it

    def ask(self) -> np.ndarray:
        """The next batch (n, 6) inside the bounds."""
        o = self.options
        if self.told < o.de_evaluations:
            X = self.de.ask()
            self.genotypes = None
            with np.errstate(divide="ignore", invalid="ignore"):
                self.unit = np.where(self.span > 0, (X - self.lower) / self.span, 0.0)
            return X
        if self.strategy is None or self.generations * o.hop_popsize + o.hop_popsize > o.hop_evaluations \
                or self.strategy.should_stop():
            self.start_hop()
        self.genotypes = np.array([self.strategy.ask() for _ in range(o.hop_popsize)])
        self.unit = self.into_box(self.genotypes.ravel()).reshape(len(self.genotypes), -1)
        return np.clip(self.lower + self.unit * self.span, self.lower, self.upper)

    def start_hop(self) -> None:
        """A new CMA-ES at the best point so far, with the next step of the cycle."""
        step = self.options.steps[self.hops % len(self.options.steps)]
        start = self.from_box.inverse(np.array(self.best_unit, dtype=float))
        self.strategy = self.cmaes.CMA(mean=start, sigma=step, population_size=self.options.hop_popsize,
                                       seed=int(self.seeds.integers(2**31)))
        self.hops += 1
        self.generations = 0

    def tell(self, scored) -> None:
        """Keep the best point, and give the asked generation its J (penalty: J of eq. 7 with its violation)."""
        J = np.asarray(scored["J"], dtype=float)
        best = int(np.argmin(J))
        if J[best] < self.best_J:
            self.best_J, self.best_unit = float(J[best]), self.unit[best].copy()
        self.told += len(J)
        if self.genotypes is None:
            self.de.tell(scored)
        else:
            self.strategy.tell(list(zip(self.genotypes, J.tolist())))
            self.generations += 1
