"""Process pool: bit-identical to one process, same tuned parameters whatever the worker count."""

import numpy as np
import pytest

import fpid
from fpid.tuning.pool import WorkerPool


@pytest.mark.e2e
def test_pool_is_bit_identical_to_one_process(problem):
    X = np.random.default_rng(11).uniform(*problem.bounds.T, (37, 6))
    single = problem.raw_metrics(X)
    with WorkerPool(problem, 2) as evaluator:
        pooled = evaluator(X)
    np.testing.assert_array_equal(pooled, single)


@pytest.mark.e2e
def test_problem_evaluate_takes_any_evaluator(problem):
    """The pool is one evaluator; any callable X -> raw metrics is another."""
    X = np.random.default_rng(12).uniform(*problem.bounds.T, (9, 6))
    calls = []

    def counting(batch):
        calls.append(len(batch))
        return problem.raw_metrics(batch)

    with WorkerPool(problem, 2) as pool:
        pooled = problem.evaluate(X, evaluator=pool)
    np.testing.assert_array_equal(pooled.to_numpy(), problem.evaluate(X).to_numpy())
    np.testing.assert_array_equal(problem.evaluate(X, evaluator=counting).to_numpy(), pooled.to_numpy())
    assert calls == [9]


def test_the_old_workers_argument_still_works_with_a_deprecation_warning(problem):
    X = np.random.default_rng(13).uniform(*problem.bounds.T, (4, 6))
    with pytest.warns(DeprecationWarning, match="evaluator=fpid.tuning.WorkerPool"):
        old = problem.evaluate(X, workers=2)
    np.testing.assert_array_equal(old.to_numpy(), problem.evaluate(X).to_numpy())


@pytest.mark.e2e
def test_same_seed_same_tuned_parameters_for_one_and_two_workers():
    results = []
    for workers in (1, 2):
        cfg = fpid.compose("paper", [f"workers={workers}", "optimizer.budget=50", "optimizer.swarm_size=10", "seed=3"])
        results.append(fpid.tune(cfg))
    np.testing.assert_array_equal(results[0].best_theta, results[1].best_theta)
    assert results[0].best_J == results[1].best_J
    assert results[0].history.equals(results[1].history)
