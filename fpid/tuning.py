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


def batch_columns(problem: Problem, batch: int, first: int, X: np.ndarray, scored: dict) -> dict:
    """History columns (arrays) of one batch: iteration (batch), particle, evaluation, six parameters, scores."""
    count = X.shape[0]
    columns = {"iteration": np.full(count, batch), "particle": np.arange(count),
               "evaluation": np.arange(first, first + count)}
    columns.update({name: X[:, index] for index, name in enumerate(problem.names)})
    columns.update(scored)
    return columns


def history_table(name: str, batches: list[dict]) -> pd.DataFrame:
    """The batches' columns as one DataFrame, the optimizer's name first: one pandas frame per run, not per batch."""
    table = pd.DataFrame({key: np.concatenate([batch[key] for batch in batches]) for key in batches[0]})
    table.insert(0, "optimizer", name)
    return table


def settings_record(problem: Problem) -> dict:
    """Everything that shapes the tuning result (not workers), as plain JSON values."""
    parts = asdict(problem.settings)
    parts.pop("workers")
    return json.loads(json.dumps(parts, sort_keys=True, default=lambda value: np.asarray(value).tolist()))


def settings_digest(problem: Problem) -> str:
    """Hash of settings_record: resume refuses a mismatch."""
    return hashlib.sha256(json.dumps(settings_record(problem), sort_keys=True).encode()).hexdigest()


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


def incumbent(best: tuple | None, batches: list[dict], constraints: str) -> tuple:
    """(J, violation, batch, position) of the best evaluation so far after the last batch; the earlier one on a tie."""
    batch = len(batches) - 1
    J, violation = batches[batch]["J"], batches[batch]["violation"]
    position = int(rank(J, violation, constraints)[0])
    top = (J[position], violation[position], batch, position)
    if best is None:
        return top
    return best if rank(np.array([best[0], top[0]]), np.array([best[1], top[1]]), constraints)[0] == 0 else top


def best_series(batches: list[dict], best: tuple) -> pd.Series:
    """The best evaluation's row."""
    columns = batches[best[2]]
    return pd.Series({key: column[best[3]] for key, column in columns.items()})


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
    batches: list[dict] = []
    best = None
    if resume:
        frames = store.read_checkpoint(checkpoint, digest, record)
        replay(optimizer, frames, settings.name)
        for frame in frames:
            batches.append({key: frame[key].to_numpy() for key in frame.columns if key != "optimizer"})
            best = incumbent(best, batches, settings.constraints)
    evaluations = sum(len(batch["J"]) for batch in batches)
    timing: list[dict] = []
    saved, saved_at = len(batches), time.perf_counter()  # batches in the checkpoint file, and when

    def save():
        store.write_checkpoint(history_table(settings.name, batches), len(batches), digest, checkpoint, record)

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
            scored = problem.score_columns(evaluator(X))
            evaluating = time.perf_counter() - started - asking
            batches.append(batch_columns(problem, len(batches), evaluations, X, scored))
            evaluations += len(X)
            started = time.perf_counter()
            if len(X) == len(asked):  # a batch cut by the budget ends the run untold
                optimizer.tell(scored)
            timing.append({"iteration": len(batches) - 1, "evaluations": len(X), "evaluate_s": evaluating,
                           "ask_tell_s": asking + time.perf_counter() - started})
            if checkpoint is not None and (saved == 0 or time.perf_counter() - saved_at >= CHECKPOINT_SECONDS):
                save()
                saved, saved_at = len(batches), time.perf_counter()
            best = incumbent(best, batches, settings.constraints)
            if on_batch is not None:
                on_batch(evaluations, best_series(batches, best))
        if checkpoint is not None and len(batches) > saved:
            save()
    except BaseException:  # an interrupt, a dead pool, a failing callback: keep every completed batch
        if checkpoint is not None and len(batches) > saved:
            save()
        raise
    finally:
        if own_evaluator:
            evaluator.close()
    history = history_table(settings.name, batches)
    theta = np.array([batches[best[2]][name][best[3]] for name in PARAMETER_NAMES], dtype=float)
    return TuneResult(theta, float(best[0]), history, pd.DataFrame(timing))
