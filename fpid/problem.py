"""Problem: theta (n, 6) -> closed-loop metrics -> eq. 7 fitness and constraint violation."""

import numpy as np
import pandas as pd

from fpid import signals
from fpid.config import PARAMETER_NAMES, Settings
from fpid.fuzzy import SLOT_TABLE
from fpid.kernel import METRICS, TRACE_FIELDS, closed_loop
from fpid.plant import discretise

METRIC_COLUMNS = METRICS[:5]  # ITAE, Ts, OS, Eu, Sr: the paper's five
METRIC_NAMES = METRIC_COLUMNS + ("TV",)  # with rudder travel
FEASIBILITY_EPSILON = 1e-12


def check_theta(X, width: int = len(PARAMETER_NAMES)) -> np.ndarray:
    """X as a float array (n, width); ValueError on a wrong shape or a non-finite entry."""
    X = np.asarray(X, dtype=float)
    if X.ndim == 1:
        X = X[None, :]
    if X.ndim != 2 or X.shape[1] != width:
        raise ValueError(f"theta: expected shape (n, {width}), got {X.shape}")
    if not np.all(np.isfinite(X)):
        raise ValueError("theta: every parameter must be finite")
    return np.ascontiguousarray(X)


class Problem:
    """The tuning problem of one config: bounds, baseline, batched evaluation and traces."""

    names = PARAMETER_NAMES

    def __init__(self, cfg):
        self.settings = Settings.parse(cfg)
        s = self.settings
        self.plant = discretise(s.plant.num, s.plant.den, s.sim.dt)
        _, noise_generator = signals.random_streams(s.seed)
        self.reference = signals.reference(s.sim)
        self.disturbance = signals.disturbance(s.sim)
        self.noise = signals.noise(s.sim, noise_generator)
        self.baseline = s.controller.baseline.copy()
        self.bounds = s.bounds.copy()
        self._evaluator = None
        base = self.raw_metrics(self.baseline)[0]
        if base[5]:
            raise ValueError("controller: the baseline fuzzy PID diverges; "
                             "fitness normalisation needs a stable baseline")
        self.baseline_metrics = {**dict(zip(METRIC_COLUMNS, base[:5])), "TV": base[6]}

    def _run(self, X: np.ndarray, traces: np.ndarray) -> np.ndarray:
        """Kernel call for X (n, 6); fills traces when its first axis is n."""
        s = self.settings
        metrics = np.zeros((X.shape[0], len(METRICS)))
        closed_loop(
            X, self.plant.A, self.plant.B, self.plant.C, SLOT_TABLE, s.controller.output_scales, s.sim.dt,
            s.controller.u_max, s.controller.derivative_filter, s.fitness.saturation_fraction,
            s.fitness.settling_band, s.controller.derivative_kick, self.reference, self.disturbance,
            self.noise, metrics, traces,
        )
        return metrics

    def raw_metrics(self, X) -> np.ndarray:
        """Kernel metrics (n, 6): ITAE, Ts, OS, Eu, Sr, diverged, in one process."""
        return self._run(check_theta(X), np.zeros((0, 0, len(TRACE_FIELDS))))

    def score(self, raw: np.ndarray) -> pd.DataFrame:
        """Eq. 7 fitness J, its unpenalised objective, constraint violation and feasibility for raw metrics (n, 6)."""
        f = self.settings.fitness
        w = f.weights
        base = self.baseline_metrics
        itae, settling, overshoot, energy, saturation, diverged = raw[:, :6].T
        settling_scale = f.settling_time_scale or base["Ts"]
        violation = np.maximum(0.0, energy / base["Eu"] - 1.0 - f.energy_tolerance)
        if f.saturation_tolerance is not None:
            violation += np.maximum(0.0, saturation - base["Sr"] - f.saturation_tolerance)
        violation[violation < FEASIBILITY_EPSILON] = 0.0
        objective = (
            w["itae"] * itae / base["ITAE"]
            + w["energy"] * energy / base["Eu"]
            + w["overshoot"] * np.maximum(0.0, overshoot - f.overshoot_tolerance)
            + w["settling_time"] * settling / settling_scale
            + w["saturation"] * saturation
        )
        fitness = objective + f.penalty * violation
        diverged = diverged > 0
        fitness = np.where(diverged, f.divergence_penalty, np.minimum(fitness, f.divergence_penalty))
        objective = np.where(diverged, f.divergence_penalty, np.minimum(objective, f.divergence_penalty))
        violation = np.where(diverged, f.divergence_penalty, violation)
        frame = pd.DataFrame(raw[:, :5], columns=list(METRIC_COLUMNS))
        frame["TV"] = raw[:, 6]
        frame["J"] = fitness
        frame["violation"] = violation
        frame["feasible"] = violation == 0.0
        frame["objective"] = objective
        return frame

    def constraints(self, scored: pd.DataFrame) -> np.ndarray:
        """G <= 0 (n, 2) of a multi-objective run: overshoot over its tolerance, saturation over its limit."""
        f = self.settings.fitness
        overshoot = scored.OS.to_numpy() - f.overshoot_tolerance
        limit = np.inf if f.saturation_tolerance is None else self.baseline_metrics["Sr"] + f.saturation_tolerance
        saturation = scored.Sr.to_numpy() - limit
        G = np.column_stack([overshoot, np.maximum(saturation, -1.0)])
        return np.where(scored.violation.to_numpy()[:, None] >= f.divergence_penalty, f.divergence_penalty, G)

    def evaluate(self, X, workers: int | None = None) -> pd.DataFrame:
        """Metrics, J and feasibility for X (n, 6); workers > 1 uses a process pool kept on the problem."""
        X = check_theta(X)
        workers = 1 if workers is None else workers
        if workers < 1:
            raise ValueError(f"workers: expected a whole number >= 1, got {workers}")
        if workers == 1:
            return self.score(self.raw_metrics(X))
        if self._evaluator is None or self._evaluator.workers != workers:
            from fpid.evaluate import Evaluator

            self.close()
            self._evaluator = Evaluator(self, workers)
        return self.score(self._evaluator(X))

    def simulate(self, theta) -> pd.DataFrame:
        """Full trace of one parameter vector: t, r, z, e, ec, u, kp, ki, kd per sample."""
        X = check_theta(theta)
        if X.shape[0] != 1:
            raise ValueError(f"theta: simulate takes one parameter vector, got {X.shape[0]}")
        traces = np.zeros((1, self.settings.sim.samples, len(TRACE_FIELDS)))
        self._run(X, traces)
        return pd.DataFrame(traces[0], columns=list(TRACE_FIELDS))

    def close(self) -> None:
        """Shut down the worker pool, if one was started."""
        if self._evaluator is not None:
            self._evaluator.close()
            self._evaluator = None

    def __getstate__(self):
        state = self.__dict__.copy()
        state["_evaluator"] = None
        return state

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()
