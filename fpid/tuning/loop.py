"""tune(problem): one ask -> evaluate -> score -> tell loop for every optimizer, checkpointed, resumable by replay."""

import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import NamedTuple

import numpy as np
import pandas as pd

from fpid.names import PARAMETER_NAMES
from fpid.problem.conditions import random_streams
from fpid.problem.fitness import rank
from fpid.problem.problem import Problem
from fpid.settings.digest import check_same_settings, settings_digest, settings_record
from fpid.store.checkpoint import read_checkpoint, write_checkpoint
from fpid.store.files import CHECKPOINT
from fpid.tuning.optimizers import make_optimizer
from fpid.tuning.pool import WorkerPool

CHECKPOINT_SECONDS = 1.0  # a checkpoint after the first batch, then at most once a second, and on any exit


@dataclass
class TuneResult:
    """Best parameters (6,), their J, every evaluation (history) and the time of each batch (timing)."""

    best_theta: np.ndarray
    best_J: float
    history: pd.DataFrame
    timing: pd.DataFrame


class Incumbent(NamedTuple):
    """The best evaluation so far: its J, its violation, and where it is (batch, row in the batch)."""

    J: float
    violation: float
    batch: int
    position: int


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


def incumbent(best: Incumbent | None, batches: list[dict], constraints: str) -> Incumbent:
    """The best evaluation so far after the last batch; the earlier one on a tie."""
    batch = len(batches) - 1
    J, violation = batches[batch]["J"], batches[batch]["violation"]
    position = int(rank(J, violation, constraints)[0])
    top = Incumbent(J[position], violation[position], batch, position)
    if best is None:
        return top
    return best if rank(np.array([best.J, top.J]), np.array([best.violation, top.violation]), constraints)[0] == 0 \
        else top


def best_series(batches: list[dict], best: Incumbent) -> pd.Series:
    """The best evaluation's row."""
    columns = batches[best.batch]
    return pd.Series({key: column[best.position] for key, column in columns.items()})


def given_result(problem: Problem) -> TuneResult:
    """optimizer.budget = 0: nothing tuned; the given controller (settings.given, else the baseline), no history."""
    given = problem.settings.given
    theta = given.theta.copy() if given is not None else problem.baseline.copy()
    scored = problem.score_columns(problem.raw_metrics(theta))
    history = history_table(problem.settings.optimizer.name, [batch_columns(problem, 0, 0, theta[None, :], scored)])
    timing = pd.DataFrame({"iteration": [], "evaluations": [], "evaluate_s": [], "ask_tell_s": []})
    return TuneResult(theta, float(scored["J"][0]), history.iloc[:0], timing.astype({"iteration": int,
                                                                                       "evaluations": int}))


def tune(problem: Problem, *, evaluator: Callable[[np.ndarray], np.ndarray] | None = None,
         checkpoint: Path | None = None, resume: bool = False,
         on_batch: Callable[[int, pd.Series], None] | None = None) -> TuneResult:
    """Run the problem's optimizer for its budget; with `checkpoint` (a run dir), save after each batch and resume.

    evaluator: X -> raw metrics (a WorkerPool; None: a pool of settings.workers, closed at the end).
    on_batch(evaluations so far, best row so far) is called after every batch.
    """
    settings = problem.settings.optimizer
    if settings.budget == 0:
        return given_result(problem)
    generator, _ = random_streams(problem.settings.seed)
    optimizer = make_optimizer(problem, generator)
    digest, record = settings_digest(problem.settings), settings_record(problem.settings)
    batches: list[dict] = []
    timing: list[dict] = []  # every batch's, across resumes
    best = None
    if resume:
        saved = read_checkpoint(checkpoint)
        check_same_settings(saved.note, problem.settings, Path(checkpoint) / CHECKPOINT)
        replay(optimizer, saved.batches, settings.name)
        for frame in saved.batches:
            batches.append({key: frame[key].to_numpy() for key in frame.columns if key != "optimizer"})
            best = incumbent(best, batches, settings.constraints)
        timing = saved.timing
    evaluations = sum(len(batch["J"]) for batch in batches)
    saved, saved_at = len(batches), time.perf_counter()  # batches in the checkpoint file, and when

    def save():
        note = {"digest": digest, "batches": len(batches), "settings": record, "timing": timing}
        write_checkpoint(history_table(settings.name, batches), checkpoint, note)

    own_pool = WorkerPool(problem, problem.settings.workers) if evaluator is None else None
    evaluator = evaluator or own_pool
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
    except BaseException:  # an interrupt, a dead pool, a failing callback: stop the workers, keep every batch
        if own_pool is not None:
            own_pool.terminate()
        if checkpoint is not None and len(batches) > saved:
            save()
        raise
    if own_pool is not None:
        own_pool.close()
    history = history_table(settings.name, batches)
    timing = pd.DataFrame(timing, columns=["iteration", "evaluations", "evaluate_s", "ask_tell_s"])
    theta = np.array([batches[best.batch][name][best.position] for name in PARAMETER_NAMES], dtype=float)
    return TuneResult(theta, float(best.J), history, timing)
