"""fitness.saturation_measure: samples (the share of held samples at or above the level) or soft (each 0..1)."""

import numpy as np
import pytest

import fpid
from fpid.names import RAW_METRICS as METRICS

THETA_STAR = np.array([600.0, 0.0, 59.268, 2.26379, 0.16784, 2.9020])  # the samples problem's optimum (issue 20)


def problems():
    """The paper problem under both measures."""
    return fpid.Problem(fpid.compose("paper")), fpid.Problem(fpid.compose("paper", ["fitness.saturation_measure=soft"]))


def test_an_unknown_measure_names_its_key():
    with pytest.raises(ValueError, match="fitness.saturation_measure: expected one of samples, soft"):
        fpid.Problem(fpid.compose("paper", ["fitness.saturation_measure=hard"]))


def test_soft_changes_only_the_saturation_in_the_term_the_baseline_and_the_cap():
    samples, soft = problems()
    X = np.vstack([THETA_STAR, np.random.default_rng(0).uniform(*samples.bounds.T, (40, 6))])
    raw = samples.raw_metrics(X)
    np.testing.assert_array_equal(raw, soft.raw_metrics(X))
    hard, smooth = samples.score_columns(raw), soft.score_columns(raw)
    assert "Sr_soft" not in hard and "Sr_soft" in smooth
    for name in ("ITAE", "Ts", "OS", "Eu", "Sr", "TV", "stable"):
        np.testing.assert_array_equal(hard[name], smooth[name])
    np.testing.assert_array_equal(smooth["Sr_soft"], raw[:, 0, METRICS.index("Sr_soft")])
    finite = (hard["objective"] < 1e5) & (smooth["objective"] < 1e5)
    np.testing.assert_allclose((smooth["objective"] - hard["objective"])[finite],
                               3.0 * (smooth["Sr_soft"] - hard["Sr"])[finite], atol=1e-12)
    base = soft.condition_baselines[0]
    assert base[METRICS.index("Sr_soft")] < base[METRICS.index("Sr")]
    over = smooth["Sr_soft"] - base[METRICS.index("Sr_soft")] - 0.001
    energy = smooth["Eu"] / base[3] - 1.0 - 0.02
    stable = smooth["stable"]
    expected = np.maximum(0.0, energy) + np.maximum(0.0, over)
    expected[expected < 1e-12] = 0.0
    np.testing.assert_allclose(smooth["violation"][stable], expected[stable], rtol=1e-12, atol=1e-15)


def test_the_soft_share_has_no_steps_where_the_count_has_them():
    """A fine slice of ke through the samples optimum: Sr steps by a sample (1e-4); Sr_soft moves by far less."""
    samples, _ = problems()
    X = np.repeat(THETA_STAR[None], 401, axis=0)
    X[:, 3] = np.linspace(2.2628, 2.2648, 401)
    raw = samples.raw_metrics(X)[:, 0]
    counted, weighted = raw[:, METRICS.index("Sr")], raw[:, METRICS.index("Sr_soft")]
    assert np.abs(np.diff(counted)).max() >= 1e-4 - 1e-12  # a sample enters or leaves the count
    assert np.abs(np.diff(weighted)).max() < 1e-5
