"""Benchmark: kernel particle-steps per second on one core, and the pool's 2-worker speed-up."""

import argparse
import statistics
import time

import numpy as np

from fpid.evaluate import Evaluator
from fpid.hydra_compose import compose
from fpid.problem import Problem


def median_seconds(function, repeats: int) -> float:
    """Median wall time (s) of `repeats` calls."""
    timings = []
    for _ in range(repeats):
        start = time.perf_counter()
        function()
        timings.append(time.perf_counter() - start)
    return statistics.median(timings)


def main(argv=None) -> None:
    """Print the kernel throughput and the evaluator speed-up, medians over repeats."""
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--particles", type=int, default=256)
    parser.add_argument("--repeats", type=int, default=7)
    args = parser.parse_args(argv)
    problem = Problem(compose("paper"))
    rng = np.random.default_rng(0)
    lower, upper = problem.bounds.T
    X = rng.uniform(lower, upper, (args.particles, lower.size))
    samples = problem.settings.sim.samples
    diverged = int(problem.raw_metrics(X)[:, 5].sum())
    kernel = median_seconds(lambda: problem.raw_metrics(X), args.repeats)
    steps = args.particles * samples
    print(f"kernel: {args.particles} particles x {samples} steps, median {kernel * 1e3:.1f} ms "
          f"-> {steps / kernel:.3g} particle-steps/s on one core "
          f"({kernel / steps * 1e9:.1f} ns/step; {diverged} diverged early)")
    timings = {}
    for workers in (1, 2):
        with Evaluator(problem, workers) as evaluator:
            evaluator(X)
            timings[workers] = median_seconds(lambda: evaluator(X), args.repeats)
        print(f"evaluator: {workers} worker(s), {args.particles} particles, median {timings[workers] * 1e3:.1f} ms")
    print(f"speed-up 2 vs 1 worker: {timings[1] / timings[2]:.2f}x")


if __name__ == "__main__":
    main()
