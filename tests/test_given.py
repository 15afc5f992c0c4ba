"""optimizer.budget=0: a given controller evaluated as the tuned row, nothing tuned; its keys validated."""

import numpy as np
import pytest

import fpid
from fpid.names import PARAMETER_NAMES


def test_budget_zero_returns_the_given_controller_untuned():
    cfg = fpid.compose("paper", ["optimizer.budget=0", "given.kp0=400", "given.ku=2"])
    result = fpid.tune(cfg)
    problem = fpid.Problem(cfg)
    expected = problem.baseline.copy()
    expected[PARAMETER_NAMES.index("kp0")], expected[PARAMETER_NAMES.index("ku")] = 400.0, 2.0
    np.testing.assert_array_equal(result.best_theta, expected)  # unset parameters: the baseline's
    assert result.best_J == problem.evaluate(expected).J.iloc[0]
    assert len(result.history) == 0 and len(result.timing) == 0
    assert {"J", "feasible", "kp0"} <= set(result.history.columns)


def test_budget_zero_without_a_given_controller_evaluates_the_baseline():
    result = fpid.tune(fpid.compose("paper", ["optimizer.budget=0"]))
    np.testing.assert_array_equal(result.best_theta, fpid.Problem(fpid.compose("paper")).baseline)


@pytest.mark.parametrize("overrides, message", [
    (["given.kp0=400"], "given.kp0: a given controller is evaluated instead of tuned; add optimizer.budget=0"),
    (["optimizer.budget=0", "given.ki0=abc"], "given.ki0: expected a number"),
    (["optimizer.budget=0", "given.kp0=1", "given.recorded={Energy: 1}"], "given.recorded.Energy: not a metric"),
])
def test_a_bad_given_controller_names_its_key(overrides, message):
    with pytest.raises(ValueError, match=message):
        fpid.Problem(fpid.compose("paper", overrides))


def test_a_front_needs_evaluations():
    with pytest.raises(ValueError, match="optimizer.budget: 0 evaluates one given controller; nsga2 needs"):
        fpid.Problem(fpid.compose("pareto", ["optimizer.budget=0"]))
