"""Benchmark: SIMD and reference kernels side by side, scenario batches, and the pool's 2-worker speed-up."""

import argparse
import statistics
import sys
import threading
import time
from contextlib import contextmanager

import numpy as np

from fpid.model.compiling import compile_notice
from fpid.problem.problem import Problem
from fpid.settings.compose import compose
from fpid.tuning.pool import WorkerPool


def seconds(function) -> float:
    """Wall time (s) of one call."""
    start = time.perf_counter()
    function()
    return time.perf_counter() - start


def spread(timings: list[float]) -> str:
    """Median with the range, in ms."""
    return f"median {statistics.median(timings) * 1e3:.1f} ms (range {min(timings) * 1e3:.0f}-{max(timings) * 1e3:.0f})"


def repeated(repeats: int, what: str):
    """range(repeats) with a bar on stderr that goes when done (the bar moves between timed calls, never in one)."""
    from tqdm import tqdm

    return tqdm(range(repeats), desc=f"timing {what}", unit="repeat", file=sys.stderr, leave=False, dynamic_ncols=True)


@contextmanager
def ticking(what: str):
    """The seconds spent so far on stderr, once a second, while the block runs (a subprocess timed whole)."""
    from tqdm import tqdm

    done = threading.Event()
    with tqdm(desc=f"timing {what}", bar_format="{desc}: {elapsed}", file=sys.stderr, leave=False) as bar:
        def tick():
            while not done.wait(1.0):
                bar.refresh()

        thread = threading.Thread(target=tick, daemon=True)
        thread.start()
        try:
            yield
        finally:
            done.set()
            thread.join()


def vector_path() -> str:
    """Which SIMD registers numba compiles for here (NUMBA_CPU_NAME honoured): read from a small probe's assembly."""
    import numba
    from llvmlite import binding

    @numba.njit
    def probe(x, y):
        for i in range(x.shape[0]):
            x[i] = x[i] * y[i] + 1.0

    vector = np.zeros(64)
    probe(vector, vector)
    assembly = probe.inspect_asm(probe.signatures[0])
    name = numba.config.CPU_NAME or binding.get_host_cpu_name()
    if "zmm" in assembly:
        return f"AVX-512 (8 doubles a register) for {name}"
    if "ymm" in assembly:
        return f"AVX2 (4 doubles a register, no AVX-512) for {name}"
    return f"SSE2 (2 doubles a register) for {name}"


def paired(problem: Problem, X: np.ndarray, repeats: int) -> dict[str, list[float]]:
    """Reference and SIMD kernel timings of X, alternately (after one untimed call of each)."""
    timings = {"reference": [], "simd": []}
    for fast in (False, True):
        problem.fast = fast
        problem.raw_metrics(X)
    for _ in repeated(repeats, f"both kernels on {X.shape[0]} particles"):
        for name, fast in (("reference", False), ("simd", True)):
            problem.fast = fast
            timings[name].append(seconds(lambda: problem.raw_metrics(X)))
    problem.fast = True
    return timings


def kernels(problem: Problem, counts, repeats: int, path: str) -> None:
    """Print both kernels' particle-steps per second on one core and their paired ratio; path: vector_path()."""
    samples = problem.settings.sim.samples
    lower, upper = problem.bounds.T
    print(f"kernels on one core, {path}; timed alternately:")
    for count in counts:
        X = np.random.default_rng(0).uniform(lower, upper, (count, lower.size))
        timings = paired(problem, X, repeats)
        rates = {name: count * samples / statistics.median(values) for name, values in timings.items()}
        ratios = [a / b for a, b in zip(timings["reference"], timings["simd"], strict=True)]
        print(f"  {count} paper particles x {samples} steps: reference {rates['reference']:.3g}, "
              f"SIMD {rates['simd']:.3g} particle-steps/s -> {statistics.median(ratios):.2f}x "
              f"(median of paired ratios; SIMD {spread(timings['simd'])})")


def scenarios(X: np.ndarray, repeats: int) -> None:
    """Candidates x the robust experiment's conditions in one call against one condition alone (SIMD kernel)."""
    robust = Problem(compose("robust"))
    conditions, steps = robust.conditions, X.shape[0] * robust.settings.sim.samples
    single, batched = [], []
    robust.raw_metrics(X)
    for _ in repeated(repeats, f"{X.shape[0]} candidates x {conditions} conditions"):  # alternately: one machine
        single.append(seconds(lambda: robust.raw_metrics(X, conditions=1)))
        batched.append(seconds(lambda: robust.raw_metrics(X)))
    single_rate = steps / statistics.median(single)
    batch_rate = steps * conditions / statistics.median(batched)
    print(f"scenarios: {X.shape[0]} candidates x {conditions} conditions (+experiment=robust) in one call, "
          f"{spread(batched)}\n  -> {batch_rate:.3g} particle-steps/s against {single_rate:.3g} for one condition "
          f"alone: {batch_rate / single_rate:.2f}x")


def pool(problem: Problem, X: np.ndarray, repeats: int) -> float:
    """1 and 2 workers timed alternately on the SIMD kernel; the 2-worker particle-steps per second back."""
    with WorkerPool(problem, 1) as one, WorkerPool(problem, 2) as two:
        one(X), two(X)
        timings = {1: [], 2: []}
        for _ in repeated(repeats, "1 and 2 workers"):
            timings[1].append(seconds(lambda: one(X)))
            timings[2].append(seconds(lambda: two(X)))
    ratios = [a / b for a, b in zip(timings[1], timings[2], strict=True)]
    steps = X.shape[0] * problem.settings.sim.samples
    for workers in (1, 2):
        print(f"evaluator: {workers} worker(s), {X.shape[0]} particles, {spread(timings[workers])} -> "
              f"{steps / statistics.median(timings[workers]):.3g} particle-steps/s")
    print(f"speed-up 2 vs 1 worker: {statistics.median(timings[1]) / statistics.median(timings[2]):.2f}x "
          f"(median of paired ratios {statistics.median(ratios):.2f}x)")
    return steps / statistics.median(timings[2])


def wall(command: list[str]) -> float:
    """Wall time (s) of one command line run from the repository root; RuntimeError when it fails."""
    import subprocess
    from pathlib import Path

    start = time.perf_counter()
    result = subprocess.run([sys.executable, *command], cwd=Path(__file__).resolve().parents[2],
                            capture_output=True, text=True)
    if result.returncode != 0:
        raise RuntimeError(f"{' '.join(command)}: exit {result.returncode}: {result.stderr[-500:]}")
    return time.perf_counter() - start


def runs(count: int, jobs: int, rate: float, problem: Problem) -> None:
    """A warm paper run (figures and traces on), count times, and a jobs-seed sweep as the README recommends.

    rate: the 2-worker particle-steps per second, which prices the sweep's pure compute of the paper problem.
    """
    import tempfile

    with tempfile.TemporaryDirectory() as folder:
        times = [wall(["-m", "fpid.run", "+experiment=paper", "progress=false", f"hydra.run.dir={folder}/run{i}"])
                 for i in repeated(count + 1, "warm paper runs")][1:]  # the first warms the caches
        print(f"warm paper run (figures and traces): median {statistics.median(times):.2f} s of {count} "
              f"(range {min(times):.2f}-{max(times):.2f})")
        if jobs:
            with ticking(f"a {jobs}-job seed sweep"):
                took = wall(["-m", "fpid.run", "-m", "+experiment=paper", f"seed=range(0,{jobs})", "figures=false",
                             "traces=false", "progress=false", "workers=1", "hydra/launcher=joblib",
                             "hydra.launcher.n_jobs=2", f"hydra.sweep.dir={folder}/sweep"])
            settings = problem.settings
            compute = jobs * settings.optimizer.budget * settings.sim.samples / rate
            print(f"{jobs}-job seed sweep (joblib, 2 jobs at a time, workers=1): {took:.1f} s wall, "
                  f"{took / compute:.2f}x its pure compute ({compute:.1f} s at {rate:.3g} particle-steps/s)")


def main(argv=None) -> None:
    """Print the kernels side by side, the scenario batch and the evaluator speed-up."""
    parser = argparse.ArgumentParser(prog="python -m fpid.bench", description=__doc__)
    parser.add_argument("--particles", type=int, nargs="+", default=[256, 1024])
    parser.add_argument("--repeats", type=int, default=7)
    parser.add_argument("--warm-runs", type=int, default=0, help="also time this many warm paper runs")
    parser.add_argument("--sweep-jobs", type=int, default=0,
                        help="with --warm-runs: also time a seed sweep of this size")
    args = parser.parse_args(argv)
    path = vector_path()  # compiles its probe every time: outside the compile notice
    with compile_notice(lambda text: print(f"fpid.bench: {text}", file=sys.stderr)):
        problem = Problem(compose("paper"))
        kernels(problem, args.particles, args.repeats, path)
        X = np.random.default_rng(0).uniform(*problem.bounds.T, (args.particles[0], 6))
        scenarios(X, args.repeats)
    rate = pool(problem, X, args.repeats)
    if args.warm_runs:
        runs(args.warm_runs, args.sweep_jobs, rate, problem)

