"""The optimizer settings: which one, its budget and constraint rule, and each optimizer's validated options.

conf/optimizer/NAME.yaml; no optimizer library is imported here.
"""

from collections.abc import Mapping
from dataclasses import dataclass

from fpid.names import METRIC_NAMES
from fpid.settings.values import boolean, choice, number
from fpid.settings.values import section as subsection

CONSTRAINT_RULES = ("penalty", "feasibility_first")
FEASIBILITY_FIRST = ("pso", "de", "ga", "tpe", "random", "nsga2")  # cmaes: pymoo's CMA-ES sees one objective only
TOPOLOGIES = ("global", "ring", "von_neumann")  # PSO neighbourhoods: whose best each particle follows
MULTI_OBJECTIVE = ("nsga2",)  # constraints as G <= 0 on overshoot and saturation; the energy cap is an objective


def _count(section: Mapping, key: str, minimum: int = 1, default=None) -> int:
    """A whole number >= minimum at optimizer.key."""
    return number(section, key, "optimizer", minimum=minimum, integer=True, default=default)


@dataclass(frozen=True)
class PsoOptions:
    """Our PSO: swarm size, inertia schedule, coefficients, velocity clamp (fraction of range), policies."""

    swarm_size: int
    inertia_start: float
    inertia_end: float
    c1: float
    c2: float
    velocity_clamp: float
    bounds_policy: str
    include_baseline: bool
    topology: str
    restart_patience: int | None


def pso_options(section: Mapping) -> PsoOptions:
    """Validated PSO options."""
    inertia = section.get("inertia") or {}
    patience = section.get("restart_patience")
    return PsoOptions(
        swarm_size=_count(section, "swarm_size"),
        inertia_start=number(inertia, "start", "optimizer.inertia", minimum=0.0),
        inertia_end=number(inertia, "end", "optimizer.inertia", minimum=0.0),
        c1=number(section, "c1", "optimizer", minimum=0.0),
        c2=number(section, "c2", "optimizer", minimum=0.0),
        velocity_clamp=number(section, "velocity_clamp", "optimizer", above=0.0),
        bounds_policy=choice(section, "bounds_policy", ("clip", "reflect"), "clip"),
        include_baseline=boolean(section, "include_baseline", "optimizer", True),
        topology=choice(section, "topology", TOPOLOGIES, "global"),
        restart_patience=None if patience is None else _count(section, "restart_patience"),
    )


@dataclass(frozen=True)
class PopulationOptions:
    """pymoo's DE and GA: population size, DE variant, crossover rate CR and weight F (DE only)."""

    pop_size: int
    include_baseline: bool
    variant: str = "DE/rand/1/bin"
    crossover: float = 0.9
    weight: float = 0.8


def population_options(section: Mapping) -> PopulationOptions:
    """Validated DE or GA options."""
    return PopulationOptions(
        pop_size=_count(section, "pop_size", minimum=4),
        include_baseline=boolean(section, "include_baseline", "optimizer", True),
        variant=str(section.get("variant", "DE/rand/1/bin")),
        crossover=number(section, "crossover", "optimizer", minimum=0.0, default=0.9),
        weight=number(section, "weight", "optimizer", minimum=0.0, default=0.8),
    )


@dataclass(frozen=True)
class CmaesOptions:
    """pymoo's CMA-ES: step size in the unit box, population (null: CMA's default), IPOP restarts, start."""

    sigma: float
    popsize: int | None
    restarts: int
    include_baseline: bool


def cmaes_options(section: Mapping) -> CmaesOptions:
    """Validated CMA-ES options."""
    popsize = section.get("popsize")
    return CmaesOptions(
        sigma=number(section, "sigma", "optimizer", above=0.0),
        popsize=None if popsize is None else _count(section, "popsize", minimum=2),
        restarts=_count(section, "restarts", minimum=0, default=0),
        include_baseline=boolean(section, "include_baseline", "optimizer", True),
    )


@dataclass(frozen=True)
class TpeOptions:
    """Optuna's TPE: trials asked per batch, random start-up trials, sampler flags, shared storage."""

    batch_size: int
    startup_trials: int
    multivariate: bool
    constant_liar: bool
    storage: str | None
    study_name: str | None
    include_baseline: bool


def tpe_options(section: Mapping) -> TpeOptions:
    """Validated TPE options."""
    storage = section.get("storage")
    study = section.get("study_name")
    return TpeOptions(
        batch_size=_count(section, "batch_size"),
        startup_trials=_count(section, "startup_trials", minimum=0),
        multivariate=boolean(section, "multivariate", "optimizer", True),
        constant_liar=boolean(section, "constant_liar", "optimizer", True),
        storage=None if storage is None else str(storage),
        study_name=None if study is None else str(study),
        include_baseline=boolean(section, "include_baseline", "optimizer", True),
    )


@dataclass(frozen=True)
class RandomOptions:
    """Scrambled Sobol points: how many per batch."""

    batch_size: int
    include_baseline: bool


def random_options(section: Mapping) -> RandomOptions:
    """Validated random-search options."""
    return RandomOptions(batch_size=_count(section, "batch_size"),
                         include_baseline=boolean(section, "include_baseline", "optimizer", True))


@dataclass(frozen=True)
class ParetoOptions:
    """pymoo's NSGA-II: population size, the metrics minimised together, the baseline in the first population."""

    pop_size: int
    objectives: tuple
    include_baseline: bool


def pareto_options(section: Mapping) -> ParetoOptions:
    """Validated NSGA-II options; objectives are two or three distinct metric names."""
    objectives = tuple(section.get("objectives") or ())
    unknown = [name for name in objectives if name not in METRIC_NAMES]
    if unknown or len(set(objectives)) != len(objectives) or not 2 <= len(objectives) <= 3:
        raise ValueError(f"optimizer.objectives: expected 2 or 3 distinct of {', '.join(METRIC_NAMES)}, "
                         f"got {list(objectives)}")
    return ParetoOptions(pop_size=_count(section, "pop_size", minimum=4), objectives=objectives,
                         include_baseline=boolean(section, "include_baseline", "optimizer", True))


@dataclass(frozen=True)
class DeCmaOptions:
    """DE then CMA-ES hops: the DE phase's evaluations and DE's options, each hop's population, size and steps."""

    de_evaluations: int = 1530
    pop_size: int = 30
    include_baseline: bool = True
    variant: str = "DE/rand/1/bin"
    crossover: float = 0.9
    weight: float = 0.8
    hop_popsize: int = 12
    hop_evaluations: int = 1200
    steps: tuple = (0.1, 0.03, 0.2, 0.01)


def de_cma_options(section: Mapping) -> DeCmaOptions:
    """Validated de_cma options (conf/optimizer/de_cma.yaml)."""
    default = DeCmaOptions()
    steps = section.get("steps", default.steps)
    if not isinstance(steps, (list, tuple)) or not steps:
        raise ValueError(f"optimizer.steps: expected a list of initial steps (fractions of each range), got {steps!r}")
    steps = tuple(number({"step": step}, "step", f"optimizer.steps[{index}]", above=0.0)
                  for index, step in enumerate(steps))
    options = DeCmaOptions(
        de_evaluations=_count(section, "de_evaluations", minimum=0, default=default.de_evaluations),
        pop_size=_count(section, "pop_size", minimum=4, default=default.pop_size),
        include_baseline=boolean(section, "include_baseline", "optimizer", default.include_baseline),
        variant=str(section.get("variant", default.variant)),
        crossover=number(section, "crossover", "optimizer", minimum=0.0, default=default.crossover),
        weight=number(section, "weight", "optimizer", minimum=0.0, default=default.weight),
        hop_popsize=_count(section, "hop_popsize", minimum=2, default=default.hop_popsize),
        hop_evaluations=_count(section, "hop_evaluations", default=default.hop_evaluations),
        steps=steps,
    )
    if options.hop_evaluations < options.hop_popsize:
        raise ValueError(f"optimizer.hop_evaluations: expected at least optimizer.hop_popsize = {options.hop_popsize} "
                         f"(one generation), got {options.hop_evaluations}")
    return options


PARSERS = {"pso": pso_options, "de": population_options, "ga": population_options, "cmaes": cmaes_options,
           "tpe": tpe_options, "random": random_options, "nsga2": pareto_options, "de_cma": de_cma_options}


@dataclass(frozen=True)
class OptimizerSettings:
    """Which optimizer, its budget (closed-loop evaluations), its constraint rule and its own options."""

    name: str
    budget: int
    constraints: str
    options: object

    @classmethod
    def parse(cls, cfg: Mapping) -> "OptimizerSettings":
        """Validated optimizer settings from cfg['optimizer']."""
        values = subsection(cfg, "optimizer")
        name = choice(values, "name", tuple(PARSERS), "pso")
        constraints = choice(values, "constraints", CONSTRAINT_RULES, "penalty")
        if constraints == "feasibility_first" and name not in FEASIBILITY_FIRST:
            raise ValueError(f"optimizer.constraints: {name} supports only penalty "
                             f"(feasibility_first: {', '.join(FEASIBILITY_FIRST)})")
        budget = number(values, "budget", "optimizer", minimum=0, integer=True)  # 0: evaluate, do not tune
        if budget == 0 and name in MULTI_OBJECTIVE:
            raise ValueError(f"optimizer.budget: 0 evaluates one given controller; {name} needs evaluations for "
                             "a front")
        return cls(name, budget, constraints, PARSERS[name](values))
