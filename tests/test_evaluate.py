"""Process pool: bit-identical to one process, same tuned parameters whatever the worker count."""

import numpy as np

import fpid
from fpid.evaluate import Evaluator


def test_pool_is_bit_identical_to_one_process(problem):
    X = np.random.default_rng(11).uniform(*problem.bounds.T, (37, 6))
    single = problem.raw_metrics(X)
    with Evaluator(problem, 2) as evaluator:
        pooled = evaluator(X)
    np.testing.assert_array_equal(pooled, single)


def test_problem_evaluate_with_workers(problem):
    X = np.random.default_rng(12).uniform(*problem.bounds.T, (9, 6))
    try:
        np.testing.assert_array_equal(problem.evaluate(X, workers=2).to_numpy(), problem.evaluate(X).to_numpy())
    finally:
        problem.close()


def test_same_seed_same_tuned_parameters_for_one_and_two_workers():
    results = []
    for workers in (1, 2):
        cfg = fpid.compose("paper", [f"workers={workers}", "optimizer.budget=50", "optimizer.swarm_size=10", "seed=3"])
        results.append(fpid.tune(cfg))
    np.testing.assert_array_equal(results[0].best_theta, results[1].best_theta)
    assert results[0].best_J == results[1].best_J
    assert results[0].history.equals(results[1].history)
