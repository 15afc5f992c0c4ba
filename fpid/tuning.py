"""tune(cfg): one ask -> evaluate -> score -> tell loop for every optimizer, checkpointed after every batch."""

import hashlib
import json
import time
from collections.abc import Callable
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np
import pandas as pd

from fpid import signals, store
from fpid.config import PARAMETER_NAMES
from fpid.evaluate import Evaluator
from fpid.optimizers import make_optimizer
from fpid.problem import Problem
from fpid.pso import rank

CHECKPOINT_SECONDS = 1.0  # a checkpoint after the first batch, then at most once a second, and on any exit


@dataclass
class TuneResult:
    """Best parameters (6,), their J, every evaluation (history) and the time of each batch (timing)."""

    best_theta: np.ndarray
    best_J: float
    history: pd.DataFrame
    timing: pd.DataFrame

    def to_pandas(self) -> pd.DataFrame:
        """The history DataFrame."""
        return self.history


def history_rows(problem: Problem, batch: int, first: int, X: np.ndarray, scored: pd.DataFrame) -> pd.DataFrame:
    """History rows of one batch: optimizer, iteration (batch), particle, evaluation, six parameters, scores."""
    count = X.shape[0]
    columns = {"optimizer": problem.settings.optimizer.name, "iteration": batch, "particle": np.arange(count),
               "evaluation": np.arange(first, first + count)}
    columns.update({name: X[:, index] for index, name in enumerate(problem.names)})
    columns.update({name: scored[name].to_numpy() for name in scored.columns})
    return pd.DataFrame(columns, index=pd.RangeIndex(count))


def settings_record(problem: Problem) -> dict:
    """Everything that shapes the tuning result (not workers), as plain JSON values."""
    parts = asdict(problem.settings)
    parts.pop("workers")
    return json.loads(json.dumps(parts, sort_keys=True, default=lambda value: np.asarray(value).tolist()))


def settings_digest(problem: Problem) -> str:
    """Hash of settings_record: resume refuses a mismatch."""
    return hashlib.sha256(json.dumps(settings_record(problem), sort_keys=True).encode()).hexdigest()


def best_row(history: pd.DataFrame, constraints: str) -> int:
    """Position of the best evaluation by the constraint rule (the swarm's own ranking); earliest on ties."""
    return int(rank(history.J.to_numpy(), history.violation.to_numpy(), constraints)[0])


def replay(optimizer, frames: list[pd.DataFrame], name: str) -> None:
    """Re-ask and re-tell the recorded batches, evaluating nothing; ValueError if an ask differs from the record."""
    if not optimizer.replayable:
        return  # a shared Optuna storage holds the study itself
    for frame in frames:
        asked = optimizer.ask()
        if not np.array_equal(asked[: len(frame)], frame[list(PARAMETER_NAMES)].to_numpy()):
            raise ValueError(f"resume: replaying {name} did not reproduce batch {int(frame.iteration.iloc[0])} of the "
                             "checkpoint, so it cannot continue bit for bit; start the run again")
        if len(frame) == len(asked):
            optimizer.tell(frame)


def incumbent(best: pd.DataFrame | None, frame: pd.DataFrame, constraints: str) -> pd.DataFrame:
    """The best evaluation so far (one row) after one more batch; the earlier one on a tie."""
    top = frame.iloc[[best_row(frame, constraints)]]
    if best is None:
        return top
    J = np.array([best.J.iloc[0], top.J.iloc[0]])
    violation = np.array([best.violation.iloc[0], top.violation.iloc[0]])
    return best if rank(J, violation, constraints)[0] == 0 else top


def tune(cfg, *, problem: Problem | None = None, evaluator: Evaluator | None = None,
         checkpoint: Path | None = None, resume: bool = False,
         on_batch: Callable[[int, pd.Series], None] | None = None) -> TuneResult:
    """Run the optimizer of cfg for its budget; with `checkpoint` (a run dir), save after each batch and resume.

    on_batch(evaluations so far, best row so far) is called after every batch.
    """
    problem = problem or Problem(cfg)
    settings = problem.settings.optimizer
    generator, _ = signals.random_streams(problem.settings.seed)
    optimizer = make_optimizer(problem, generator)
    digest, record = settings_digest(problem), settings_record(problem)
    frames: list[pd.DataFrame] = []
    if resume:
        frames = store.read_checkpoint(checkpoint, digest, settings_record(problem))
        replay(optimizer, frames, settings.name)
    evaluations = sum(len(frame) for frame in frames)
    best = None
    for frame in frames:
        best = incumbent(best, frame, settings.constraints)
    timing: list[dict] = []
    saved, saved_at = len(frames), time.perf_counter()  # batches in the checkpoint file, and when
    own_evaluator = evaluator is None
    evaluator = evaluator or Evaluator(problem, problem.settings.workers)
    try:
        while evaluations < settings.budget:
            started = time.perf_counter()
            asked = optimizer.ask()
            if len(asked) == 0:
                break  # the optimizer stopped by itself (e.g. CMA-ES without restarts left)
            X = asked[: settings.budget - evaluations]
            asking = time.perf_counter() - started
            scored = problem.score(evaluator(X))
            evaluating = time.perf_counter() - started - asking
            frame = history_rows(problem, len(frames), evaluations, X, scored)
            frames.append(frame)
            evaluations += len(X)
            started = time.perf_counter()
            if len(X) == len(asked):  # a batch cut by the budget ends the run untold
                optimizer.tell(frame)
            timing.append({"iteration": len(frames) - 1, "evaluations": len(X), "evaluate_s": evaluating,
                           "ask_tell_s": asking + time.perf_counter() - started})
            if checkpoint is not None and (saved == 0 or time.perf_counter() - saved_at >= CHECKPOINT_SECONDS):
                store.write_checkpoint(frames, digest, checkpoint, record)
                saved, saved_at = len(frames), time.perf_counter()
            best = incumbent(best, frame, settings.constraints)
            if on_batch is not None:
                on_batch(evaluations, best.iloc[0])
        if checkpoint is not None and len(frames) > saved:
            store.write_checkpoint(frames, digest, checkpoint, record)
    except BaseException:  # an interrupt, a dead pool, a failing callback: keep every completed batch
        if checkpoint is not None and len(frames) > saved:
            store.write_checkpoint(frames, digest, checkpoint, record)
        raise
    finally:
        if own_evaluator:
            evaluator.close()
    history = pd.concat(frames, ignore_index=True)
    theta = best[list(PARAMETER_NAMES)].to_numpy(dtype=float)[0]
    return TuneResult(theta, float(best.J.iloc[0]), history, pd.DataFrame(timing))
