"""Problem: theta (n, 6) -> closed-loop metrics in every condition -> eq. 7 fitness and constraint violation."""

import warnings

import numpy as np
import pandas as pd

from fpid.model.fuzzy import PACKED_RULES, SLOT_TABLE
from fpid.model.kernel import KernelSettings, closed_loop
from fpid.model.plant import discretise
from fpid.model.simd import STATES, fast_metrics
from fpid.names import DIVERGED, METRIC_INDICES, PARAMETER_NAMES, RAW_METRICS, TRACE_FIELDS
from fpid.problem import fitness
from fpid.problem.conditions import build_conditions, noise, random_streams
from fpid.settings.settings import Settings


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


def kernel_settings(settings: Settings) -> KernelSettings:
    """The scalar settings both kernels take, from a run's settings."""
    c = settings.controller
    return KernelSettings(c.output_scales, settings.sim.dt, c.u_max, c.derivative_filter,
                          settings.fitness.saturation_fraction, settings.fitness.settling_band, c.derivative_kick,
                          c.anti_windup == "back_calculation", c.tracking_time)


class Problem:
    """The tuning problem of one config: bounds, baseline, batched evaluation and traces, in this process."""

    names = PARAMETER_NAMES

    def __init__(self, cfg):
        self.settings = Settings.parse(cfg)
        s = self.settings
        self.plant = discretise(s.plant.num, s.plant.den, s.sim.dt)
        _, noise_generator = random_streams(s.seed)
        self.noise = noise(s.sim, noise_generator)
        self.baseline = s.controller.baseline.copy()
        self.bounds = s.bounds.copy()
        self.fast = self.plant.A.shape[0] == STATES  # the SIMD kernel (bit-identical); else the reference
        self.kernel_settings = kernel_settings(s)
        self.stacked = build_conditions(s, self.plant)  # the run's own condition first
        self.scenario_index = list(self.stacked.scenario_index)
        base = self.raw_metrics(self.baseline)[0]
        for index, row in enumerate(base):
            if row[DIVERGED]:
                where = "" if index == 0 else f" in fitness.scenarios[{self.scenario_index.index(index)}]"
                raise ValueError(f"controller: the baseline fuzzy PID diverges{where}; "
                                 "fitness normalisation needs a stable baseline")
        self.condition_baselines = base
        self.baseline_metrics = {name: base[0, index] for name, index in METRIC_INDICES.items()}

    @property
    def conditions(self) -> int:
        """Distinct conditions the kernel simulates per candidate (the run's own first)."""
        return self.stacked.references.shape[0]

    def _run(self, X: np.ndarray, traces: np.ndarray, count: int | None = None) -> np.ndarray:
        """Kernel call for X (n, 6) over the first `count` conditions (all); fills traces (condition 0) when given.

        Metrics alone come from the SIMD kernel when `fast` (a 4-state plant), traces from the reference one.
        """
        c = self.stacked
        used = slice(0, count or self.conditions)
        metrics = np.zeros((X.shape[0], used.stop, len(RAW_METRICS)))
        plants = (c.A[used], c.B[used], c.C[used])
        signals = (c.commands[used], c.references[used], c.disturbances[used], self.noise)
        if traces.shape[0] == 0 and self.fast:
            fast_metrics(X, *plants, PACKED_RULES, *self.kernel_settings, *signals, metrics=metrics)
        else:
            closed_loop(X, *plants, SLOT_TABLE, *self.kernel_settings, *signals, metrics, traces)
        return metrics

    def raw_metrics(self, X, conditions: int | None = None) -> np.ndarray:
        """Kernel metrics (n, conditions, 9), columns fpid.names.RAW_METRICS, in one process.

        conditions: only the first ones (the run's own is first); None: all.
        """
        return self._run(check_theta(X), np.zeros((0, 0, len(TRACE_FIELDS))), conditions)

    def condition_scores(self, raw: np.ndarray, condition: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Eq. 7 objective, violation and divergence (n,) of raw metrics (n, conditions, 9) in one condition.

        Normalised by the baseline fuzzy PID under that same condition.
        """
        return fitness.condition_scores(self.settings.fitness, raw[:, condition], self.condition_baselines[condition])

    def score(self, raw: np.ndarray) -> pd.DataFrame:
        """`score_columns` as a DataFrame."""
        return pd.DataFrame(self.score_columns(raw))

    def score_columns(self, raw: np.ndarray) -> dict[str, np.ndarray]:
        """Eq. 7 fitness J, objective, violation and feasibility for raw metrics (n, conditions, 9) or (n, 9).

        With fitness.scenarios each scenario is normalised by the baseline under it, the objectives are
        aggregated (mean, worst or cvar) and the violations summed; the metric columns stay the run's own.
        """
        raw = raw[:, None, :] if raw.ndim == 2 else raw
        return fitness.scores(self.settings.fitness, raw, self.condition_baselines, self.stacked.scenario_index)

    def constraints(self, scored) -> np.ndarray:
        """G <= 0 (n, 3) of a multi-objective run: overshoot over tolerance, saturation over its limit, not stable."""
        return fitness.multi_objective_constraints(self.settings.fitness, scored, self.condition_baselines[0])

    def evaluate(self, X, evaluator=None, *, workers: int | None = None) -> pd.DataFrame:
        """Metrics, J and feasibility for X (n, 6); evaluator: any callable X -> raw metrics (a WorkerPool)."""
        X = check_theta(X)
        if workers is not None:
            warnings.warn("Problem.evaluate(X, workers=k) is deprecated and evaluates in this process; pass "
                          "evaluator=fpid.tuning.WorkerPool(problem, k) for a process pool", DeprecationWarning,
                          stacklevel=2)
            if workers < 1:
                raise ValueError(f"workers: expected a whole number >= 1, got {workers}")
        return self.score(self.raw_metrics(X) if evaluator is None else evaluator(X))

    def simulate(self, theta) -> pd.DataFrame:
        """Full trace of one parameter vector in the run's own condition: fpid.names.TRACE_FIELDS per sample."""
        X = check_theta(theta)
        if X.shape[0] != 1:
            raise ValueError(f"theta: simulate takes one parameter vector, got {X.shape[0]}")
        traces = np.zeros((1, self.settings.sim.samples, len(TRACE_FIELDS)))
        self._run(X, traces, count=1)
        return pd.DataFrame(traces[0], columns=list(TRACE_FIELDS))
