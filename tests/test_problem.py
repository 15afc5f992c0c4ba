"""Problem API, eq. 7 fitness on hand-computed cases, divergence and bad input."""

import numpy as np
import pandas as pd
import pytest

import fpid


def test_api_shapes(problem):
    assert problem.names == ("kp0", "ki0", "kd0", "ke", "kec", "ku")
    np.testing.assert_array_equal(problem.baseline[:3], [300, 0.5, 35])
    assert problem.bounds.shape == (6, 2) and np.all(problem.bounds[:, 0] <= problem.bounds[:, 1])
    frame = problem.evaluate(np.tile(problem.baseline, (3, 1)))
    assert list(frame.columns[:9]) == ["ITAE", "Ts", "OS", "Eu", "Sr", "TV", "stable", "J", "violation"]
    assert "feasible" in frame and len(frame) == 3
    trace = problem.simulate(problem.baseline)
    assert list(trace.columns) == ["t", "r", "z", "e", "ec", "u", "kp", "ki", "kd"]
    assert len(trace) == problem.settings.sim.samples


def test_baseline_lands_in_the_papers_band(problem):
    base = problem.baseline_metrics
    assert 0.10 <= base["OS"] <= 0.20
    assert abs(base["Eu"] / 7980 - 1) <= 0.25
    assert base["Sr"] < 0.01


def hand_fitness(b, itae, ts, os, eu, sr, weights=(1.0, 0.10, 1.2, 0.6, 3.0)):
    """Eq. 7 written out for one point with the default tolerances and penalty."""
    w_itae, w_energy, w_os, w_ts, w_sr = weights
    violation = max(0.0, eu / b["Eu"] - 1.02) + max(0.0, sr - b["Sr"] - 0.001)
    return (w_itae * itae / b["ITAE"] + w_energy * eu / b["Eu"] + w_os * max(0.0, os - 0.02)
            + w_ts * ts / b["Ts"] + w_sr * sr + 1000.0 * violation), violation


@pytest.mark.parametrize("factors", [
    (0.5, 0.7, 0.01, 1.0, 0.004),   # feasible, overshoot inside its free band
    (0.5, 0.7, 0.10, 1.00, 0.0),    # overshoot above the band
    (0.4, 0.6, 0.0, 1.05, 0.004),   # energy 5 % over baseline: 3 % violation
    (0.4, 0.6, 0.0, 1.0, 0.0065),   # saturation 0.0025 over baseline: 0.0015 violation
])
def test_fitness_on_hand_computed_cases(problem, factors):
    b = problem.baseline_metrics
    itae, ts, os, eu, sr = b["ITAE"] * factors[0], b["Ts"] * factors[1], factors[2], b["Eu"] * factors[3], factors[4]
    expected, violation = hand_fitness(b, itae, ts, os, eu, sr)
    row = problem.score(np.array([[itae, ts, os, eu, sr, 0.0, 12.5, 1.0]])).iloc[0]  # not diverged, TV 12.5, stable
    assert row.J == pytest.approx(expected, rel=1e-12)
    assert row.violation == pytest.approx(violation, rel=1e-12)
    assert row.feasible == (violation == 0)


def test_baseline_fitness_by_hand(problem):
    b = problem.baseline_metrics
    expected = 1.0 + 0.10 + 1.2 * max(0.0, b["OS"] - 0.02) + 0.6 + 3.0 * b["Sr"]
    row = problem.evaluate(problem.baseline).iloc[0]
    assert row.J == pytest.approx(expected, rel=1e-12) and row.feasible


def test_weights_come_from_the_config():
    cfg = fpid.compose("paper", ["fitness.weights.itae=2.0", "fitness.weights.saturation=0"])
    problem = fpid.Problem(cfg)
    b = problem.baseline_metrics
    expected, _ = hand_fitness(b, b["ITAE"], b["Ts"], b["OS"], b["Eu"], b["Sr"], (2.0, 0.10, 1.2, 0.6, 0.0))
    assert problem.evaluate(problem.baseline).J.iloc[0] == pytest.approx(expected, rel=1e-12)


def test_diverging_loop_gets_a_large_finite_fitness(problem):
    frame = problem.evaluate([[-300, 0, -35, 3, 0.45, 1], [5e4, 5e3, 0.0, 3, 0.45, 1]])
    assert np.all(np.isfinite(frame.to_numpy(dtype=float)))
    assert not frame.feasible.any()
    assert np.all(frame.J >= 1e5)


@pytest.mark.parametrize("bad", [np.full((2, 6), np.nan), np.ones((2, 5)), np.ones((2, 3, 6)), [[np.inf] * 6]])
def test_bad_theta_is_refused(problem, bad):
    with pytest.raises(ValueError, match="theta"):
        problem.evaluate(bad)


def test_simulate_takes_one_vector(problem):
    with pytest.raises(ValueError, match="one parameter vector"):
        problem.simulate(np.ones((2, 6)))


def test_evaluate_returns_a_dataframe_with_one_row_per_particle(problem):
    frame = problem.evaluate(np.tile(problem.baseline, (5, 1)))
    assert isinstance(frame, pd.DataFrame) and len(frame) == 5
    assert frame.J.nunique() == 1
