"""Problem: theta (n, 6) -> closed-loop metrics in every scenario -> eq. 7 fitness and constraint violation."""

import dataclasses

import numpy as np
import pandas as pd

from fpid import signals
from fpid.config import PARAMETER_NAMES, SCENARIO_KEYS, Settings
from fpid.fuzzy import PACKED_RULES, SLOT_TABLE
from fpid.kernel import METRICS, TRACE_FIELDS, closed_loop
from fpid.simd import STATES, fast_metrics
from fpid.plant import deviate, discretise

METRIC_COLUMNS = METRICS[:5]  # ITAE, Ts, OS, Eu, Sr: the paper's five
METRIC_NAMES = METRIC_COLUMNS + ("TV",)  # with rudder travel
FEASIBILITY_EPSILON = 1e-12
UNSTABLE_VIOLATION = 1.0  # constraint violation of a response that is not stable (unsettled or oscillating)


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


def aggregate(values: np.ndarray, mode: str, alpha: float = 0.2) -> np.ndarray:
    """Per row of values (n, S): the mean, the worst (largest), or CVaR, the mean over the worst alpha share.

    CVaR weighs the floor(alpha S) largest values fully and the next one by the remaining fraction
    (Rockafellar and Uryasev's discrete form), so alpha = 1 is the mean and alpha <= 1 / S the worst.
    """
    values = np.asarray(values, dtype=float)
    if mode == "mean":
        return values.mean(axis=1)
    if mode == "worst":
        return values.max(axis=1)
    ordered = -np.sort(-values, axis=1)
    share = alpha * values.shape[1]
    weights = np.clip(share - np.arange(values.shape[1]), 0.0, 1.0)
    return ordered @ weights / weights.sum()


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
        self.fast = self.plant.A.shape[0] == STATES  # the SIMD kernel (bit-identical); else the reference
        self._build_conditions()
        base = self.raw_metrics(self.baseline)[0]
        for index, row in enumerate(base):
            if row[5]:
                where = "" if index == 0 else f" in fitness.scenarios[{self.scenario_index.index(index)}]"
                raise ValueError(f"controller: the baseline fuzzy PID diverges{where}; "
                                 "fitness normalisation needs a stable baseline")
        self.condition_baselines = base
        self.baseline_metrics = {**dict(zip(METRIC_COLUMNS, base[0, :5])), "TV": base[0, 6]}

    def _build_conditions(self) -> None:
        """Stacked plants, commands, references and disturbances: the run's own condition, then each new scenario."""
        s = self.settings
        plants, references, disturbances = [self.plant], [self.reference], [self.disturbance]
        keys = [None]  # condition 0 is the run's own, matched by `nominal`
        self.scenario_index = []  # fitness.scenarios[i] -> its condition (0: the run's own)
        for scenario in s.fitness.scenarios:
            deviation = {k: v for k, v in scenario.items() if k not in SCENARIO_KEYS and v != 0.0}
            sim = dataclasses.replace(s.sim, step=scenario.get("step", s.sim.step),
                                      disturbance_amplitude=scenario.get("disturbance", s.sim.disturbance_amplitude))
            key = (tuple(sorted(deviation.items())), sim.step, sim.disturbance_amplitude)
            nominal = (deviation == {} and sim.step == s.sim.step
                       and sim.disturbance_amplitude == s.sim.disturbance_amplitude)
            if nominal or key in keys:
                self.scenario_index.append(0 if nominal else keys.index(key))
                continue
            self.scenario_index.append(len(keys))
            keys.append(key)
            plants.append(discretise(*deviate(s.plant.num, s.plant.den, deviation), s.sim.dt))
            references.append(signals.reference(sim))
            disturbances.append(signals.disturbance(sim))
        self.A = np.ascontiguousarray(np.stack([plant.A for plant in plants]))
        self.B = np.ascontiguousarray(np.stack([plant.B for plant in plants]))
        self.C = np.ascontiguousarray(np.stack([plant.C for plant in plants]))
        self.references = np.ascontiguousarray(np.stack(references))
        self.commands = np.ascontiguousarray(np.stack([signals.shaped_command(r, s.sim.dt, s.controller)
                                                       for r in references]))
        self.disturbances = np.ascontiguousarray(np.stack(disturbances))

    @property
    def conditions(self) -> int:
        """Distinct conditions the kernel simulates per candidate (the run's own first)."""
        return self.references.shape[0]

    def _run(self, X: np.ndarray, traces: np.ndarray, conditions: int | None = None) -> np.ndarray:
        """Kernel call for X (n, 6) over the first `conditions` (all); fills traces (condition 0) when its first axis is n.

        Metrics alone come from the SIMD kernel when `fast` (a 4-state plant), traces from the reference one.
        """
        s = self.settings
        c = s.controller
        used = slice(0, conditions or self.conditions)
        metrics = np.zeros((X.shape[0], used.stop, len(METRICS)))
        if traces.shape[0] == 0 and self.fast:
            fast_metrics(
                X, self.A[used], self.B[used], self.C[used], PACKED_RULES, c.output_scales, s.sim.dt,
                c.u_max, c.derivative_filter, s.fitness.saturation_fraction, s.fitness.settling_band,
                c.derivative_kick, c.anti_windup == "back_calculation", c.tracking_time, self.commands[used],
                self.references[used], self.disturbances[used], self.noise, metrics=metrics,
            )
            return metrics
        closed_loop(
            X, self.A[used], self.B[used], self.C[used], SLOT_TABLE, c.output_scales, s.sim.dt, c.u_max,
            c.derivative_filter, s.fitness.saturation_fraction, s.fitness.settling_band, c.derivative_kick,
            c.anti_windup == "back_calculation", c.tracking_time, self.commands[used], self.references[used],
            self.disturbances[used], self.noise, metrics, traces,
        )
        return metrics

    def raw_metrics(self, X, conditions: int | None = None) -> np.ndarray:
        """Kernel metrics (n, conditions, 8): ITAE, Ts, OS, Eu, Sr, diverged, TV, stable, in one process.

        conditions: only the first ones (the run's own is first); None: all.
        """
        return self._run(check_theta(X), np.zeros((0, 0, len(TRACE_FIELDS))), conditions)

    def condition_scores(self, raw: np.ndarray, condition: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Eq. 7 objective, violation and divergence (n,) of raw metrics (n, conditions, 8) in one condition.

        Normalised by the baseline fuzzy PID under that same condition.
        """
        f = self.settings.fitness
        w = f.weights
        base = self.condition_baselines[condition]
        itae, settling, overshoot, energy, saturation, diverged, _, stable = raw[:, condition].T
        settling_scale = f.settling_time_scale or base[1]
        violation = np.maximum(0.0, energy / base[3] - 1.0 - f.energy_tolerance)
        if f.saturation_tolerance is not None:
            violation += np.maximum(0.0, saturation - base[4] - f.saturation_tolerance)
        violation[violation < FEASIBILITY_EPSILON] = 0.0
        violation += np.where(stable > 0, 0.0, UNSTABLE_VIOLATION)
        objective = (
            w["itae"] * itae / base[0]
            + w["energy"] * energy / base[3]
            + w["overshoot"] * np.maximum(0.0, overshoot - f.overshoot_tolerance)
            + w["settling_time"] * settling / settling_scale
            + w["saturation"] * saturation
        )
        return objective, violation, diverged > 0

    def score(self, raw: np.ndarray) -> pd.DataFrame:
        """`score_columns` as a DataFrame."""
        return pd.DataFrame(self.score_columns(raw))

    def score_columns(self, raw: np.ndarray) -> dict[str, np.ndarray]:
        """Eq. 7 fitness J, objective, violation and feasibility for raw metrics (n, conditions, 8) or (n, 8).

        Without fitness.scenarios J is the run's own condition's. With them, each scenario is normalised by the
        baseline under it, the objectives are aggregated (mean, worst or cvar), and the violations summed over
        the scenarios; the metric columns stay the run's own condition's.
        """
        f = self.settings.fitness
        raw = raw[:, None, :] if raw.ndim == 2 else raw
        if self.scenario_index:
            parts = [self.condition_scores(raw, c) for c in self.scenario_index]
            objective = aggregate(np.column_stack([p[0] for p in parts]), f.aggregate, f.cvar_alpha)
            violation = np.sum([p[1] for p in parts], axis=0)
            diverged = np.any([p[2] for p in parts], axis=0)
        else:
            objective, violation, diverged = self.condition_scores(raw, 0)
        fitness = objective + f.penalty * violation
        fitness = np.where(diverged, f.divergence_penalty, np.minimum(fitness, f.divergence_penalty))
        objective = np.where(diverged, f.divergence_penalty, np.minimum(objective, f.divergence_penalty))
        violation = np.where(diverged, f.divergence_penalty, violation)
        own = raw[:, 0]
        columns = {name: own[:, index] for index, name in enumerate(METRIC_COLUMNS)}
        columns.update(TV=own[:, 6], stable=own[:, 7] > 0)
        if self.scenario_index:
            columns["scenarios_stable"] = np.mean(raw[:, self.scenario_index, 7] > 0, axis=1)
        columns.update(J=fitness, violation=violation, feasible=violation == 0.0, objective=objective)
        return columns

    def constraints(self, scored) -> np.ndarray:
        """G <= 0 (n, 3) of a multi-objective run: overshoot over its tolerance, saturation over its limit, not stable."""
        f = self.settings.fitness
        overshoot = np.asarray(scored["OS"]) - f.overshoot_tolerance
        limit = np.inf if f.saturation_tolerance is None else self.baseline_metrics["Sr"] + f.saturation_tolerance
        saturation = np.asarray(scored["Sr"]) - limit
        share = scored["scenarios_stable"] if "scenarios_stable" in scored else scored.get("stable", True)
        unstable = 1.0 - np.broadcast_to(np.asarray(share, dtype=float), overshoot.shape)
        G = np.column_stack([overshoot, np.maximum(saturation, -1.0), unstable])
        return np.where(np.asarray(scored["violation"])[:, None] >= f.divergence_penalty, f.divergence_penalty, G)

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
        self._run(X, traces, conditions=1)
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
