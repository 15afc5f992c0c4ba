"""What a run's figures and console table call things: each controller by who tuned it, the convergence measure."""

from dataclasses import dataclass, field

import numpy as np

from fpid.names import NOMINAL
from fpid.settings.options import MULTI_OBJECTIVE
from fpid.settings.settings import Settings

OPTIMIZER_NAMES = {"pso": "PSO", "de": "DE", "ga": "GA", "cmaes": "CMA-ES", "tpe": "TPE", "random": "random-search",
                   "nsga2": "NSGA-II"}
LABELS = {"pid": "PID", "fuzzy_pid": "fuzzy PID", "pso_fuzzy_pid": "PSO fuzzy PID",
          "nominal_pso_fuzzy_pid": "PSO fuzzy PID, tuned nominal only"}  # the paper experiment's labels


@dataclass(frozen=True)
class Captions:
    """Legend labels per controller, the convergence measure (a history column) and its axis label, the shaped command.

    shaped: the command the controller tracks (m, one value per sample) when the run shapes its step, else None.
    """

    labels: dict = field(default_factory=lambda: dict(LABELS))
    measure: str = "J"
    measure_label: str = "best J (eq. 7, dimensionless)"
    measure_title: str = "best J of eq. 7"
    shaped: np.ndarray | None = None
    shaped_label: str = ""


def aggregate_text(settings: Settings) -> str:
    """How a run's J combines its conditions: '' for one condition, else e.g. 'CVaR over the worst 20 % of 25'."""
    fitness = settings.fitness
    count = len(fitness.scenarios)
    if not count:
        return ""
    if fitness.aggregate == "cvar":
        return f"CVaR over the worst {fitness.cvar_alpha * 100:g} % of {count} conditions"
    return f"{'mean' if fitness.aggregate == 'mean' else 'worst'} of {count} conditions"


def tuned_label(settings: Settings) -> str:
    """The tuned controller's name: who tuned it and on what (a NSGA-II pick, a robust run, a given controller)."""
    optimizer = settings.optimizer
    who = OPTIMIZER_NAMES.get(optimizer.name, optimizer.name)
    if optimizer.budget == 0:
        return "the given controller (not tuned)"
    if optimizer.name in MULTI_OBJECTIVE:
        return f"{who} front point of lowest eq. 7 J"
    spread = aggregate_text(settings)
    return f"{who} fuzzy PID" + (f", robust ({spread})" if spread else "")


def controller_labels(settings: Settings) -> dict[str, str]:
    """Legend label of every controller a run compares."""
    who = OPTIMIZER_NAMES.get(settings.optimizer.name, settings.optimizer.name)
    return {"pid": "PID (baseline gains, Ku = 0)", "fuzzy_pid": "fuzzy PID (baseline)",
            "pso_fuzzy_pid": tuned_label(settings), NOMINAL: f"{who} fuzzy PID, tuned on the nominal condition only"}


def shaping_text(settings: Settings) -> str:
    """How the run shapes its command ('' when it does not)."""
    controller = settings.controller
    parts = ([f"rate limit {controller.command_rate:g} m/s"] if controller.command_rate is not None else []) + \
        ([f"prefilter {controller.prefilter:g} s"] if controller.prefilter is not None else [])
    return ", ".join(parts)


def captions(settings: Settings, command: np.ndarray) -> Captions:
    """The captions of one run; command: the command its controller tracks (m), drawn when it is shaped."""
    if settings.optimizer.name in MULTI_OBJECTIVE:
        measure, label, title = ("hypervolume", "hypervolume (objectives / baseline's)",
                                 "hypervolume of the feasible front, reference point 1.5")
    elif aggregate_text(settings):
        measure, label, title = "J", "best J (dimensionless)", f"best J: {aggregate_text(settings)}, each eq. 7"
    else:
        measure, label, title = "J", "best J (eq. 7, dimensionless)", "best J of eq. 7"
    shaping = shaping_text(settings)
    return Captions(controller_labels(settings), measure, label, title, np.asarray(command) if shaping else None,
                    f"shaped command ({shaping}): what the controller tracks" if shaping else "")


def console_names(settings: Settings) -> dict[str, str]:
    """Console row labels that differ from the controller keys: the tuned row when PSO did not tune it."""
    name = settings.optimizer.name
    if settings.optimizer.budget == 0:
        return {"pso_fuzzy_pid": "given_fuzzy_pid"}
    if name in MULTI_OBJECTIVE:
        return {"pso_fuzzy_pid": f"{name}_pick"}
    return {} if name == "pso" else {"pso_fuzzy_pid": f"{name}_fuzzy_pid"}
