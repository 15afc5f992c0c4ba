"""Benchmark: kernel particle-steps per second on one core, and the pool's 2-worker speed-up."""

import argparse
import statistics
import time

import numpy as np

from fpid.evaluate import Evaluator
from fpid.hydra_compose import compose
from fpid.problem import Problem


def seconds(function) -> float:
    """Wall time (s) of one call."""
    start = time.perf_counter()
    function()
    return time.perf_counter() - start


def spread(timings: list[float]) -> str:
    """Median with the range, in ms."""
    return f"median {statistics.median(timings) * 1e3:.1f} ms (range {min(timings) * 1e3:.0f}-{max(timings) * 1e3:.0f})"


def main(argv=None) -> None:
    """Print the kernel throughput and the evaluator speed-up; 1 and 2 workers are timed alternately."""
    parser = argparse.ArgumentParser(prog="python -m fpid.bench", description=__doc__)
    parser.add_argument("--particles", type=int, default=256)
    parser.add_argument("--repeats", type=int, default=11)
    args = parser.parse_args(argv)
    problem = Problem(compose("paper"))
    rng = np.random.default_rng(0)
    lower, upper = problem.bounds.T
    X = rng.uniform(lower, upper, (args.particles, lower.size))
    samples = problem.settings.sim.samples
    diverged = int(problem.raw_metrics(X)[:, 0, 5].sum())
    kernel = [seconds(lambda: problem.raw_metrics(X)) for _ in range(args.repeats)]
    steps = args.particles * samples
    median = statistics.median(kernel)
    print(f"kernel: {args.particles} particles x {samples} steps, {spread(kernel)}\n"
          f"  -> {steps / median:.3g} particle-steps/s on one core ({median / steps * 1e9:.1f} ns/step; "
          f"{diverged} diverged early)")
    robust = Problem(compose("robust"))
    conditions = robust.conditions
    single_scenario, batched = [], []
    for _ in range(args.repeats):  # alternately, so both see the same machine
        single_scenario.append(seconds(lambda: robust.raw_metrics(X, conditions=1)))
        batched.append(seconds(lambda: robust.raw_metrics(X)))
    single_rate = steps / statistics.median(single_scenario)
    batch_rate = steps * conditions / statistics.median(batched)
    print(f"scenarios: {args.particles} candidates x {conditions} conditions (+experiment=robust) in one call, "
          f"{spread(batched)}\n  -> {batch_rate:.3g} particle-steps/s against {single_rate:.3g} for one condition "
          f"alone: {batch_rate / single_rate:.2f}x")
    with Evaluator(problem, 1) as one, Evaluator(problem, 2) as two:
        one(X), two(X)
        timings = {1: [], 2: []}
        for _ in range(args.repeats):
            timings[1].append(seconds(lambda: one(X)))
            timings[2].append(seconds(lambda: two(X)))
    ratios = [a / b for a, b in zip(timings[1], timings[2], strict=True)]
    for workers in (1, 2):
        print(f"evaluator: {workers} worker(s), {args.particles} particles, {spread(timings[workers])}")
    print(f"speed-up 2 vs 1 worker: {statistics.median(timings[1]) / statistics.median(timings[2]):.2f}x "
          f"(median of paired ratios {statistics.median(ratios):.2f}x)")


if __name__ == "__main__":
    main()
