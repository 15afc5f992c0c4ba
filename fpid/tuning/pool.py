"""The worker pool: processes that evaluate a batch in chunks, one chunk each, replaced when they die or hang."""

import multiprocessing
import os
import signal
import time
import warnings
from multiprocessing.connection import wait

import numpy as np

from fpid.processes import die_with_parent

HANG_FACTOR = 20.0  # a chunk that takes this many times its expected time is hung
HANG_FLOOR = 30.0  # s: never declare a chunk hung sooner than this (a loaded machine, a cold cache)
WARM_UP = 56  # particles a new worker evaluates first: blocks of 32, 16 and 8, so every kernel width is loaded
PIECE_STEPS = 2e7  # particle-steps per kernel call in this process, so that a signal is seen within ~0.5 s


class WorkerError(RuntimeError):
    """A worker died, hung or failed while evaluating a chunk."""


def _serve(problem, connection, parent: int) -> None:
    """A worker: load the compiled kernel, then answer each chunk with its raw metrics until told to stop."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # Ctrl-C is the parent's job
    signal.signal(signal.SIGTERM, signal.SIG_DFL)  # the parent stops a worker at once with SIGTERM
    die_with_parent(parent)
    block = np.tile(problem.baseline, (WARM_UP, 1))
    problem.raw_metrics(block, conditions=1)  # every kernel width compiled or loaded, before any time limit
    started = time.perf_counter()
    problem.raw_metrics(block, conditions=1)
    connection.send((time.perf_counter() - started) / WARM_UP)  # ready, and the seconds a particle took (1 condition)
    while True:
        X = connection.recv()
        if X is None:
            return
        connection.send(problem.raw_metrics(X))


class Worker:
    """One worker process and the parent's end of its pipe."""

    def __init__(self, problem, context):
        self.connection, child = context.Pipe()
        self.process = context.Process(target=_serve, args=(problem, child, os.getpid()), daemon=True)
        self.process.start()
        child.close()

    def stop(self, kill: bool = False) -> None:
        """SIGTERM (or SIGKILL) now, a running kernel not waited for, then reap the process."""
        if self.process.is_alive():
            if kill:
                self.process.kill()
            else:
                self.process.terminate()
            self.process.join(timeout=2.0)
            if self.process.is_alive():  # stopped (SIGSTOP) or deaf: SIGKILL always ends it
                self.process.kill()
                self.process.join()
        self.connection.close()


class WorkerPool:
    """Raw metrics (n, conditions, 9) of X (n, 6) from `workers` processes; one worker evaluates in this process.

    A worker that dies, or whose chunk takes HANG_FACTOR times its expected time (from the chunks measured
    before it), is replaced and its chunk evaluated again with a warning; a second failure in the same batch
    is a WorkerError. Leaving the pool because of an exception (an interrupt) stops the workers at once.
    """

    def __init__(self, problem, workers: int = 2, start_method: str | None = None):
        if workers < 1:
            raise ValueError(f"workers: expected a whole number >= 1, got {workers}")
        self.problem = problem
        self.workers = workers
        available = multiprocessing.get_all_start_methods()
        self.context = multiprocessing.get_context(start_method or ("fork" if "fork" in available else "spawn"))
        if workers > 1 and multiprocessing.current_process().daemon:
            warnings.warn(f"workers={workers}: this process is daemonic (a multiprocessing-backed launcher) and "
                          "cannot start a pool; evaluating in-process", RuntimeWarning, stacklevel=2)
            self.workers = 1
        self.step_seconds = None  # seconds per particle-step in a worker, measured
        self.pool = [self._start() for _ in range(self.workers)] if self.workers > 1 else []
        for worker in self.pool:
            self._ready(worker)

    @property
    def pids(self) -> list[int]:
        """The worker processes' pids (none when evaluating in this process)."""
        return [worker.process.pid for worker in self.pool]

    def _start(self) -> Worker:
        """A new worker (fork by default: it inherits the compiled kernel)."""
        return Worker(self.problem, self.context)

    def _ready(self, worker: Worker) -> None:
        """Wait for a new worker's timing of a particle (no time limit: it may be compiling); WorkerError if it dies."""
        try:
            seconds = worker.connection.recv()
        except (EOFError, OSError):
            self.terminate()
            raise WorkerError("a worker died while starting (out of memory?)") from None
        speed = seconds / self._steps(1, conditions=1)
        self.step_seconds = speed if self.step_seconds is None else max(self.step_seconds, speed)

    def __call__(self, X: np.ndarray) -> np.ndarray:
        """Raw metrics for X, identical to a single-process evaluation bit for bit."""
        if not self.pool:
            return self._here(X)
        order = np.concatenate([np.arange(start, X.shape[0], self.workers) for start in range(self.workers)])
        chunks = [chunk for chunk in np.array_split(X[order], self.workers) if chunk.shape[0]]
        results, failed, pending = [None] * len(chunks), set(), {}
        for number in range(len(chunks)):
            self._send(number, chunks, pending, failed)
        while pending:
            oldest = min(begin for _, begin in pending.values())
            limit = max(HANG_FLOOR, HANG_FACTOR * max(self._expected(chunks[n]) for n, _ in pending.values()))
            ready = wait(list(pending), timeout=max(0.0, oldest + limit - time.perf_counter()))
            if not ready:
                number = min(pending.values(), key=lambda entry: entry[1])[0]
                self._failed(number, f"did not answer within {limit:.3g} s", chunks, pending, failed)
            for connection in ready:
                number, begin = pending.pop(connection)
                try:
                    results[number] = connection.recv()
                except (EOFError, OSError):
                    self._failed(number, "died", chunks, pending, failed)
                    continue
                self._measured(time.perf_counter() - begin, chunks[number])
        metrics = np.empty((X.shape[0], *results[0].shape[1:]))
        metrics[order] = np.concatenate(results)
        return metrics

    def _send(self, number: int, chunks, pending: dict, failed: set) -> None:
        """Give chunk `number` to its worker and note when."""
        worker = self.pool[number]
        try:
            worker.connection.send(chunks[number])
        except (BrokenPipeError, OSError):
            self._failed(number, "died", chunks, pending, failed)
            return
        pending[worker.connection] = (number, time.perf_counter())

    def _failed(self, number: int, why: str, chunks, pending: dict, failed: set) -> None:
        """Replace the worker of a lost chunk and send the chunk again; WorkerError the second time in a batch."""
        for connection, (other, _) in list(pending.items()):
            if other == number:
                del pending[connection]
        if number in failed:
            self.terminate()
            raise WorkerError(f"a worker {why} twice while evaluating chunk {number} of {len(chunks)} "
                              f"({chunks[number].shape[0]} particles); out of memory, killed or stopped?")
        failed.add(number)
        warnings.warn(f"a worker {why} while evaluating chunk {number} of {len(chunks)}; it was replaced and the "
                      "chunk runs again (a second failure of the same chunk in this batch is an error)",
                      RuntimeWarning, stacklevel=3)
        self.pool[number].stop(kill=True)
        self.pool[number] = self._start()
        self._ready(self.pool[number])
        self._send(number, chunks, pending, failed)

    def _here(self, X: np.ndarray) -> np.ndarray:
        """Evaluate in this process in pieces of about PIECE_STEPS, so that an interrupt is seen between them."""
        piece = max(32, int(PIECE_STEPS / self._steps(1)) // 32 * 32)
        parts = [self.problem.raw_metrics(X[start:start + piece]) for start in range(0, X.shape[0], piece)]
        return np.concatenate(parts) if len(parts) > 1 else parts[0]

    def _steps(self, particles: int, conditions: int | None = None) -> int:
        """Particle-steps the kernel runs for this many particles (samples x conditions each)."""
        return particles * self.problem.settings.sim.samples * (conditions or self.problem.conditions)

    def _expected(self, chunk: np.ndarray) -> float:
        """Seconds one chunk should take at the measured speed."""
        return self._steps(chunk.shape[0]) * self.step_seconds

    def _measured(self, seconds: float, chunk: np.ndarray) -> None:
        """Learn the speed from a finished chunk: a slower chunk counts at once, a faster one by halves."""
        speed = seconds / self._steps(chunk.shape[0])
        self.step_seconds = max(speed, 0.5 * self.step_seconds)

    def close(self) -> None:
        """Tell idle workers to stop and reap them."""
        for worker in self.pool:
            try:
                worker.connection.send(None)
            except (BrokenPipeError, OSError):
                pass
        for worker in self.pool:
            worker.process.join(timeout=2.0)
            worker.stop()
        self.pool = []

    def terminate(self) -> None:
        """Stop every worker at once, whatever it is computing."""
        for worker in self.pool:
            worker.stop()
        self.pool = []

    def __enter__(self):
        return self

    def __exit__(self, kind, error, trace):
        if kind is None:
            self.close()
        else:
            self.terminate()
