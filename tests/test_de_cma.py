"""optimizer=de_cma: DE then CMA-ES hops through the one loop; the hop's asks against the library, replay, budgets."""

import numpy as np
import pandas as pd
import pytest

import fpid
from fpid.tuning.optimizers import make_optimizer
from tests.interrupting import interrupted_then_resumed

SMALL = ["optimizer=de_cma", "optimizer.pop_size=8", "optimizer.de_evaluations=24", "optimizer.hop_popsize=8",
         "optimizer.hop_evaluations=32", "sim.duration=2", "workers=1", "seed=4"]


def config(budget: int, *extra):
    """A short paper problem: three DE generations of 8, then hops of four CMA-ES generations of 8."""
    return fpid.compose("paper", [f"optimizer.budget={budget}", *SMALL, *extra])


def test_de_then_hops_spend_exactly_the_budget_in_the_bounds():
    result = fpid.tune(config(100))
    history = result.history
    assert len(history) == 100 and (history.optimizer == "de_cma").all()
    assert history.groupby("iteration").size().tolist() == [8] * 12 + [4]  # the last batch cut by the budget
    assert result.best_J == history.J.min()
    lower, upper = fpid.Problem(config(100)).bounds.T
    X = history[list(fpid.Problem.names)].to_numpy()
    assert np.all((X >= lower) & (X <= upper))


def test_a_long_run_read_at_a_shorter_budget_is_the_shorter_run():
    short, long = fpid.tune(config(56)).history, fpid.tune(config(104)).history
    pd.testing.assert_frame_equal(long.iloc[:56], short)


def test_the_global_random_state_is_neither_used_nor_touched():
    np.random.seed(1)
    first = fpid.tune(config(64)).history
    state = np.random.get_state()
    np.random.seed(2)
    np.random.rand(5)
    second = fpid.tune(config(64)).history
    pd.testing.assert_frame_equal(first, second)
    np.random.seed(1)
    fpid.tune(config(64))
    assert all(np.array_equal(a, b) for a, b in zip(np.random.get_state(), state))


def test_an_interrupted_run_resumes_bit_for_bit(tmp_path):
    straight, resumed, saved = interrupted_then_resumed(config(100), tmp_path, 56)  # stopped in the hops
    assert 56 <= saved < 100
    pd.testing.assert_frame_equal(resumed.history, straight.history)


def test_a_hop_asks_what_the_cmaes_library_asks_through_pycma_bound_transform():
    """The hop against cmaes.CMA with the same seed, each candidate mapped by pycma's BoundTransform, bit for bit.

    The start sits on two bounds (Kp0 on its upper one, Ki0 at 0), as the paper problem's optimum does.
    """
    import cma
    import cmaes

    problem = fpid.Problem(config(1000, "optimizer.de_evaluations=0", "optimizer.hop_popsize=12",
                                  "optimizer.hop_evaluations=600", "optimizer.steps=[0.2]"))
    problem.baseline[0], problem.baseline[1] = problem.bounds[0, 1], problem.bounds[1, 0]  # kp0 on top, ki0 at 0
    adapter = make_optimizer(problem, np.random.default_rng(7))
    twin = np.random.Generator(type(adapter.seeds.bit_generator)())
    twin.bit_generator.state = adapter.seeds.bit_generator.state
    start = adapter.best_unit.copy()
    assert start[0] == 1.0 and start[1] == 0.0
    box = cma.BoundTransform([0, 1])
    official = cmaes.CMA(mean=box.inverse(start), sigma=0.2, population_size=12, seed=int(twin.integers(2**31)))
    target = np.array([1.0, 0.0, 0.4, 0.2, 0.03, 0.97])
    lower, upper = problem.bounds.T
    for _ in range(50):
        X = adapter.ask()
        genotypes = [official.ask() for _ in range(12)]
        U = np.array([box.transform(genotype) for genotype in genotypes])
        np.testing.assert_array_equal(adapter.unit, U)
        np.testing.assert_array_equal(X, np.clip(lower + U * (upper - lower), lower, upper))
        J = np.floor(1e3 * np.sum((U - target) ** 2, axis=1)) / 1e3 + 1e-6 * U[:, 2]  # a staircase
        adapter.tell({"J": J})
        official.tell(list(zip(genotypes, J.tolist())))
    assert adapter.hops == 1 and np.all((U >= 0) & (U <= 1))


@pytest.mark.parametrize("override, message", [
    ("optimizer.steps=[]", "optimizer.steps: expected a list"),
    ("optimizer.steps=[0.1,0]", r"optimizer.steps\[1\].step: expected a number > 0"),
    ("optimizer.hop_evaluations=4", "optimizer.hop_evaluations: expected at least optimizer.hop_popsize = 8"),
    ("optimizer.de_evaluations=-1", "optimizer.de_evaluations: expected a number >= 0"),
    ("optimizer.constraints=feasibility_first", "optimizer.constraints: de_cma supports only penalty"),
])
def test_bad_options_name_their_key(override, message):
    with pytest.raises(ValueError, match=message):
        fpid.Problem(config(100, override))
