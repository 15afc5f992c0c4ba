"""Does the fuzzy layer earn its place? Effort split by term, and a PSO-tuned plain PID."""

import numpy as np
import pandas as pd

from analysis.common import helper_module, variant
from fpid.names import KD0, KI0, KP0
from fpid.problem.problem import Problem
from fpid.tuning.loop import tune

EFFORT_TERMS = ("base P", "base I", "base D", "fuzzy P", "fuzzy I", "fuzzy D")


def replay_integral(trace: pd.DataFrame, dt: float, u_max: float) -> np.ndarray:
    """The controller's integral of e at each sample, replaying conditional integration (noise-free)."""
    e, ec = trace.e.to_numpy(), trace.ec.to_numpy()
    kp, ki, kd = trace.kp.to_numpy(), trace.ki.to_numpy(), trace.kd.to_numpy()
    integral = np.zeros(len(trace))
    for k in range(len(trace) - 1):
        raw = kp[k] * e[k] + ki[k] * integral[k] + kd[k] * ec[k]
        frozen = abs(raw) >= u_max and e[k] * raw > 0
        integral[k + 1] = integral[k] + (0.0 if frozen else e[k] * dt)
    return integral


def effort_split(problem: Problem, theta) -> pd.DataFrame:
    """Integral of |term| dt of each PID term, base (K0) and fuzzy (dK), with its share of the total."""
    theta = np.asarray(theta, dtype=float)
    trace = problem.simulate(theta)
    dt = problem.settings.sim.dt
    integral = replay_integral(trace, dt, problem.settings.controller.u_max)
    e, ec = trace.e.to_numpy(), trace.ec.to_numpy()
    terms = [theta[KP0] * e, theta[KI0] * integral, theta[KD0] * ec,
             (trace.kp.to_numpy() - theta[KP0]) * e, (trace.ki.to_numpy() - theta[KI0]) * integral,
             (trace.kd.to_numpy() - theta[KD0]) * ec]
    effort = np.array([np.sum(np.abs(term[:-1])) * dt for term in terms])
    return pd.DataFrame({"term": EFFORT_TERMS, "effort": effort, "share": effort / effort.sum()})


def plain_pid_config(cfg):
    """cfg with ku pinned to 0 and ke, kec pinned: a three-parameter PSO with the same budget."""
    pinned = {f"bounds.{name}": [float(cfg.controller[name])] * 2 for name in ("ke", "kec")}
    return variant(cfg, {**pinned, "bounds.ku": [0.0, 0.0]})


def tuned_plain_pid(cfg) -> tuple[np.ndarray, pd.Series]:
    """PSO-tuned plain PID (Kp0, Ki0, Kd0; same swarm, iterations, seed and constraints): theta, metrics."""
    plain = plain_pid_config(cfg)
    problem = Problem(plain)
    result = tune(problem)
    return result.best_theta, problem.evaluate(result.best_theta).iloc[0]


if __name__ == "__main__":
    helper_module("analysis.fuzzy_layer", "analysis.robustness",
                  "the 'Does the fuzzy layer earn its place?' section of analysis.robustness")
