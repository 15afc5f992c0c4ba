"""tune(cfg): constrained PSO over the six parameters with checkpoints after every iteration."""

import hashlib
import json
from collections.abc import Callable
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np
import pandas as pd

from fpid import signals, store
from fpid.evaluate import Evaluator
from fpid.problem import Problem
from fpid.pso import Swarm


@dataclass
class TuneResult:
    """Best parameters (6,), their J, and every evaluated particle (history DataFrame)."""

    best_theta: np.ndarray
    best_J: float
    history: pd.DataFrame

    def to_pandas(self) -> pd.DataFrame:
        """The history DataFrame."""
        return self.history


def history_rows(problem: Problem, iteration: int, X: np.ndarray, scored: pd.DataFrame) -> pd.DataFrame:
    """History rows of one iteration: iteration, particle, six parameters, metrics, J, feasible."""
    frame = pd.DataFrame(X, columns=list(problem.names))
    frame.insert(0, "particle", np.arange(X.shape[0]))
    frame.insert(0, "iteration", iteration)
    return pd.concat([frame, scored.reset_index(drop=True)], axis=1)


def settings_digest(problem: Problem) -> str:
    """Hash of everything that shapes the tuning result (not workers): resume refuses a mismatch."""
    parts = asdict(problem.settings)
    parts.pop("workers")
    text = json.dumps(parts, sort_keys=True, default=lambda value: np.asarray(value).tolist())
    return hashlib.sha256(text.encode()).hexdigest()


def make_swarm(problem: Problem) -> Swarm:
    """A swarm from the problem's PSO settings, seeded from its seed."""
    p = problem.settings.pso
    generator, _ = signals.random_streams(problem.settings.seed)
    return Swarm(problem.bounds, p.swarm_size, p.iterations, generator, inertia=(p.inertia_start, p.inertia_end),
                 c1=p.c1, c2=p.c2, velocity_clamp=p.velocity_clamp, bounds_policy=p.bounds_policy,
                 selection=p.selection, start=problem.baseline if p.include_baseline else None,
                 topology=p.topology, restart_patience=p.restart_patience)


def tune(cfg, *, problem: Problem | None = None, evaluator: Evaluator | None = None,
         checkpoint: Path | None = None, resume: bool = False,
         on_iteration: Callable[[int, Swarm], None] | None = None) -> TuneResult:
    """Run the PSO of cfg; with `checkpoint`, save after each iteration and optionally resume from it."""
    problem = problem or Problem(cfg)
    swarm = make_swarm(problem)
    frames: list[pd.DataFrame] = []
    digest = settings_digest(problem)
    if resume:
        saved = store.read_checkpoint(checkpoint)
        if saved.get("digest") != digest:
            raise ValueError(f"resume: {checkpoint} was written with other settings; "
                             "repeat the interrupted run's overrides exactly")
        swarm.restore(saved["swarm"])
        frames = list(saved["frames"])
    own_evaluator = evaluator is None
    evaluator = evaluator or Evaluator(problem, problem.settings.workers)
    try:
        while swarm.iteration <= problem.settings.pso.iterations:
            X = swarm.ask()
            scored = problem.score(evaluator(X))
            frames.append(history_rows(problem, swarm.iteration, X, scored))
            swarm.tell(scored["J"].to_numpy(), scored["violation"].to_numpy())
            if checkpoint is not None:
                store.write_checkpoint({"swarm": swarm.state(), "frames": frames, "digest": digest}, checkpoint)
            if on_iteration is not None:
                on_iteration(swarm.iteration - 1, swarm)
    finally:
        if own_evaluator:
            evaluator.close()
    history = pd.concat(frames, ignore_index=True)
    return TuneResult(swarm.best_position, swarm.best_fitness, history)
