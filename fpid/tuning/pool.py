"""The worker pool: a process pool that evaluates a batch in chunks, one chunk per worker, workers started once."""

import multiprocessing
import os
import signal
import warnings
from concurrent.futures import ProcessPoolExecutor
from concurrent.futures.process import BrokenProcessPool

import numpy as np

from fpid.processes import die_with_parent

_problem = None  # the worker's copy of the problem


def _start_worker(problem, parent: int) -> None:
    """Keep the problem in the worker and load the compiled kernel once; Ctrl-C is the parent's job."""
    global _problem
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_DFL)
    die_with_parent(parent)
    _problem = problem
    _problem.raw_metrics(problem.baseline)


def _evaluate_chunk(X: np.ndarray) -> np.ndarray:
    """Kernel metrics of one chunk in a worker."""
    return _problem.raw_metrics(X)


class WorkerError(RuntimeError):
    """A worker died or failed while evaluating a chunk."""


class WorkerPool:
    """Raw metrics (n, conditions, 8) of X (n, 6) from `workers` processes; one worker evaluates in this process."""

    def __init__(self, problem, workers: int = 2, start_method: str | None = None):
        if workers < 1:
            raise ValueError(f"workers: expected a whole number >= 1, got {workers}")
        self.problem = problem
        self.workers = workers
        self._pool = None
        available = multiprocessing.get_all_start_methods()
        self.start_method = start_method or ("fork" if "fork" in available else "spawn")
        if workers > 1 and multiprocessing.current_process().daemon:
            warnings.warn(f"workers={workers}: this process is daemonic (a multiprocessing-backed launcher) and "
                          "cannot start a pool; evaluating in-process", RuntimeWarning, stacklevel=2)
            self.workers = 1
        if self.workers > 1:
            self._pool = self._start()

    def _start(self) -> ProcessPoolExecutor:
        """A fresh pool (fork by default: works from scripts, inherits the compiled kernel)."""
        context = multiprocessing.get_context(self.start_method)
        pool = ProcessPoolExecutor(self.workers, mp_context=context, initializer=_start_worker,
                                   initargs=(self.problem, os.getpid()))
        list(pool.map(_evaluate_chunk, [self.problem.baseline[None]] * self.workers))
        return pool

    def __call__(self, X: np.ndarray) -> np.ndarray:
        """Raw metrics for X, identical to a single-process evaluation bit for bit."""
        if self._pool is None:
            return self.problem.raw_metrics(X)
        order = np.concatenate([np.arange(start, X.shape[0], self.workers) for start in range(self.workers)])
        chunks = [chunk for chunk in np.array_split(X[order], self.workers) if chunk.shape[0]]
        results, failed = self._attempt(chunks)
        if failed is not None:
            warnings.warn(f"a worker died while evaluating chunk {failed} of {len(chunks)}; the pool was replaced and "
                          "the batch runs again (a second death in the same batch is an error)", RuntimeWarning,
                          stacklevel=2)
            self._pool.shutdown(wait=False, cancel_futures=True)
            self._pool = self._start()
            results, failed = self._attempt(chunks)
        if failed is not None:
            self.close()
            raise WorkerError(f"a worker died twice while evaluating chunk {failed} of {len(chunks)} "
                              f"({chunks[failed].shape[0]} particles); out of memory or killed?")
        metrics = np.empty((X.shape[0], *results[0].shape[1:]))
        metrics[order] = np.concatenate(results)
        return metrics

    def _attempt(self, chunks) -> tuple[list | None, int | None]:
        """Results of every chunk, or the index of the first chunk lost to a broken pool."""
        futures = []
        for chunk in chunks:
            try:
                futures.append(self._pool.submit(_evaluate_chunk, chunk))
            except BrokenProcessPool:
                return None, len(futures)
        results = []
        for future in futures:
            try:
                results.append(future.result())
            except BrokenProcessPool:
                return None, len(results)
        return results, None

    def close(self) -> None:
        """Shut the pool down and forget it."""
        if self._pool is not None:
            self._pool.shutdown(wait=True, cancel_futures=True)
            self._pool = None

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()
