"""fpid: constrained PSO tuning of a six-parameter fuzzy PID depth controller."""

from fpid.hydra_compose import compose
from fpid.problem import Problem
from fpid.tuning import TuneResult, tune

__all__ = ["Problem", "TuneResult", "compose", "tune"]
