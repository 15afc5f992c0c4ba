"""Scenarios in one kernel batch, aggregation, stability verdict, command shaping and back-calculation."""

import math

import numpy as np
import pandas as pd
import pytest

import fpid
from fpid.model import metrics
from fpid.model.kernel import integrate
from fpid.problem import conditions as signals
from fpid.problem.fitness import aggregate
from fpid.settings.sections import ControllerSettings

SCENARIOS = [{"gain": -0.3, "den_s3": 0.3}, {"step": 2.0}, {"den_s2": -0.3, "step": 0.5, "disturbance": 20.0},
             {"gain": 0.0}]  # the last one is the run's own condition


def scenario_override(scenarios) -> str:
    """fitness.scenarios as a Hydra override."""
    items = ["{" + ",".join(f"{k}:{v}" for k, v in s.items()) + "}" for s in scenarios]
    return "fitness.scenarios=[" + ",".join(items) + "]"


def test_a_scenario_batch_equals_the_scenarios_run_one_by_one():
    robust = fpid.Problem(fpid.compose("paper", [scenario_override(SCENARIOS)]))
    assert robust.conditions == 4 and robust.scenario_index == [1, 2, 3, 0]
    rng = np.random.default_rng(3)
    X = rng.uniform(*robust.bounds.T, (11, 6))
    batch = robust.raw_metrics(X)
    singles = [[], ["plant.deviation.gain=-0.3", "plant.deviation.den_s3=0.3"], ["sim.step=2.0"],
               ["plant.deviation.den_s2=-0.3", "sim.step=0.5", "sim.disturbance.amplitude=20.0"]]
    for condition, overrides in enumerate(singles):
        alone = fpid.Problem(fpid.compose("paper", overrides)).raw_metrics(X)[:, 0]
        np.testing.assert_array_equal(batch[:, condition], alone)


def test_scenarios_are_normalised_by_the_baseline_under_each_and_aggregated():
    robust = fpid.Problem(fpid.compose("paper", [scenario_override(SCENARIOS[:3]), "fitness.aggregate=worst"]))
    theta = np.array([[400, 0.3, 45, 3, 0.5, 1.5]])
    objectives = []
    for overrides in (["plant.deviation.gain=-0.3", "plant.deviation.den_s3=0.3"], ["sim.step=2.0"],
                      ["plant.deviation.den_s2=-0.3", "sim.step=0.5", "sim.disturbance.amplitude=20.0"]):
        objectives.append(fpid.Problem(fpid.compose("paper", overrides)).evaluate(theta).objective.iloc[0])
    row = robust.evaluate(theta).iloc[0]
    assert row.objective == pytest.approx(max(objectives), rel=1e-12)


def test_aggregate_modes_on_known_values():
    values = np.array([[1.0, 5.0, 3.0, 2.0, 4.0]])
    assert aggregate(values, "mean")[0] == 3.0
    assert aggregate(values, "worst")[0] == 5.0
    assert aggregate(values, "cvar", 0.4)[0] == pytest.approx(4.5)  # worst two of five
    assert aggregate(values, "cvar", 0.3)[0] == pytest.approx((5.0 + 0.5 * 4.0) / 1.5)  # 1.5 scenarios
    assert aggregate(values, "cvar", 1.0)[0] == pytest.approx(3.0)
    assert aggregate(values, "cvar", 0.1)[0] == pytest.approx(5.0)


def test_a_known_limit_cycle_and_a_known_slow_settling_get_their_verdicts(problem):
    large = fpid.Problem(fpid.compose("paper", ["sim.step=5"]))
    cycle = large.evaluate(large.baseline).iloc[0]  # the 5 m saturated limit cycle
    assert not cycle.stable and not cycle.feasible and cycle.OS > 10
    slow, unsettled = problem.evaluate([[30, 0.0, 60, 3, 0.45, 0], [10, 0.0, 40, 3, 0.45, 0]]).itertuples()
    assert 8.0 < slow.Ts < 10.0 and slow.OS == 0.0 and slow.stable  # settles monotonically in the last fifth
    assert unsettled.Ts == 10.0 and not unsettled.stable and unsettled.violation >= 1.0
    assert problem.evaluate(problem.baseline).stable.iloc[0]


def test_the_kernel_verdict_equals_the_reference_on_traces():
    problem = fpid.Problem(fpid.compose("paper", ["sim.step=3"]))
    rng = np.random.default_rng(7)
    X = np.vstack([rng.uniform(*problem.bounds.T, (12, 6)), problem.baseline, [[30, 0.0, 60, 3, 0.45, 0]]])
    verdicts = problem.evaluate(X).stable.to_numpy()
    band = problem.settings.fitness.settling_band * 3.0
    expected = [metrics.stable(problem.simulate(x).e.to_numpy(), band) for x in X]
    np.testing.assert_array_equal(verdicts, expected)
    assert verdicts.any() and not verdicts.all()


def controller(**options) -> ControllerSettings:
    """Controller settings with only the command shaping set."""
    return ControllerSettings(np.zeros(6), np.zeros(3), 1.0, 0.0, False, **options)


def test_rate_limit_gives_the_known_ramp():
    dt, t = 0.001, np.arange(8001) * 0.001
    step = np.where(t >= 1.0 - 1e-12, 5.0, 0.0)
    command = signals.shaped_command(step, dt, controller(command_rate=2.0))
    k0 = int(np.argmax(step > 0))
    expected = np.minimum(5.0, 2.0 * dt * np.maximum(0, np.arange(t.size) - k0 + 1))
    np.testing.assert_allclose(command, expected, atol=1e-9)
    assert command[-1] == 5.0


def test_prefilter_gives_the_known_exponential():
    dt, t = 0.001, np.arange(5001) * 0.001
    command = signals.shaped_command(np.ones(t.size), dt, controller(prefilter=0.5))
    np.testing.assert_allclose(command, 1.0 - np.exp(-t / 0.5), atol=1e-12)


def test_back_calculation_converges_to_its_known_fixed_point():
    """Saturated with constant e: integral term ki I -> u_max - kp e + ki Tt e, so raw -> u_max + ki Tt e."""
    kp, ki, e, u_max, dt, tracking = 50.0, 2.0, 1.0, 10.0, 0.001, 0.05
    integral = 0.0
    for _ in range(20000):
        raw = kp * e + ki * integral
        integral = integrate(integral, e, raw, min(raw, u_max), u_max, ki, dt, True, tracking)
    assert kp * e + ki * integral == pytest.approx(u_max + ki * tracking * e, rel=1e-9)
    held = integrate(3.0, e, 60.0, u_max, u_max, ki, dt, False, tracking)
    assert held == 3.0  # conditional: saturated and e pushes further, the integral holds
    assert integrate(3.0, -e, 60.0, u_max, u_max, ki, dt, False, tracking) == 3.0 - dt


def test_back_calculation_equals_conditional_when_nothing_saturates():
    overrides = ["sim.step=0.1", "controller.derivative_kick=false"]
    plain = fpid.Problem(fpid.compose("paper", overrides))
    tracking = fpid.Problem(fpid.compose("paper", [*overrides, "controller.anti_windup=back_calculation"]))
    theta = np.array([[300, 0.5, 35, 3, 0.45, 1.0], [350, 2.0, 40, 2, 0.5, 1.5]])
    assert np.all(plain.evaluate(theta).Sr == 0.0)
    np.testing.assert_array_equal(plain.raw_metrics(theta), tracking.raw_metrics(theta))


def test_the_rate_limit_and_back_calculation_settle_a_10_m_step():
    overrides = ["sim.step=10", "controller.command_rate=2.5", "controller.anti_windup=back_calculation"]
    problem = fpid.Problem(fpid.compose("paper", overrides))
    row = problem.evaluate(problem.baseline).iloc[0]
    assert row.stable and row.OS < 0.05
    trace = problem.simulate(problem.baseline)
    assert trace.r.iloc[-1] == 10.0 and trace.r.max() == 10.0  # the metrics measure the unshaped command


@pytest.mark.parametrize("override, message", [
    ("fitness.scenarios=[{mass:0.1}]", "fitness.scenarios[0].mass: unknown"),
    ("fitness.scenarios=[{gain:-1.5}]", "fitness.scenarios[0].gain: expected a fraction > -1"),
    ("fitness.scenarios=[{step:0}]", "fitness.scenarios[0].step"),
    ("fitness.aggregate=median", "fitness.aggregate: expected one of mean, worst, cvar"),
    ("fitness.cvar_alpha=1.5", "fitness.cvar_alpha"),
    ("controller.anti_windup=clamp", "controller.anti_windup: expected one of conditional, back_calculation"),
    ("controller.command_rate=0", "controller.command_rate: expected a number > 0"),
    ("controller.prefilter=-1", "controller.prefilter"),
])
def test_bad_robust_settings_name_their_key(override, message):
    with pytest.raises(ValueError, match=message.replace("[", r"\[").replace("]", r"\]")):
        fpid.Problem(fpid.compose("paper", [override]))


def test_shaping_is_off_in_the_paper_experiment(paper_cfg):
    c = fpid.Problem(paper_cfg).settings.controller
    assert c.command_rate is None and c.prefilter is None and c.anti_windup == "conditional"
    assert math.isclose(fpid.Problem(paper_cfg).stacked.commands[0].max(), 1.0)


@pytest.mark.e2e
def test_a_robust_run_tunes_both_and_robustness_compares_them_over_the_envelope(tmp_path):
    from analysis.robustness import robustness
    from tests.test_app import SMALL, run_app

    directory = tmp_path / "robust"
    shown = [item for item in SMALL if item != "progress=false"]  # with the bars
    result = run_app("+experiment=robust", *shown, "sim.duration=5", "figures=false", "traces=false",
                     f"hydra.run.dir={directory}")
    assert "price of robustness" in result.stdout and "paper table" not in result.stdout
    assert "pso, nominal twin: 100%" in result.stderr  # the twin's tuning has its own bar
    metrics = pd.read_parquet(directory / "metrics.parquet")
    assert list(metrics.controller) == ["pid", "fuzzy_pid", "pso_fuzzy_pid", "nominal_pso_fuzzy_pid"]
    assert metrics.nominal_J.notna().all() and metrics.stable.dtype == bool
    scenarios = pd.read_parquet(directory / "scenarios.parquet")
    assert len(scenarios) == 4 * 25 and set(scenarios.step) == {0.5, 1.0, 2.0}
    robustness(directory, steps=[1.0], parameters=["gain"], deviations=[0.3], envelope_deviations=[-0.3, 0.3],
               envelope_steps=[1.0, 5.0])
    envelope = pd.read_parquet(directory / "robustness" / "envelope.parquet")
    assert len(envelope) == 4 * 16 and envelope.ITAE_ratio.notna().all()
    baseline = envelope[envelope.controller == "fuzzy_pid"]
    assert (baseline.ITAE_ratio == 1.0).all() and baseline.feasible.equals(baseline.stable)
    report = (directory / "robustness" / "report.md").read_text()
    assert "Price of robustness" in report and (directory / "robustness" / "envelope.png").stat().st_size > 1000
    share = (baseline.feasible & baseline.stable).mean() * 100  # the envelope's shares read as percentages
    assert f"| fuzzy_pid | 16 | {share:.1f} % |" in report
