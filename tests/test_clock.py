"""The paper's clock: a step at sim.step_time, metrics integrated from t = 0, the derivative kick at the step."""

import numpy as np
import pytest

import fpid
from fpid.model import metrics
from fpid.paper import PAPER

OFF = [0.0, 0.0, 0.0, 3.0, 0.45, 0.0]  # no control at all: z stays 0 and e equals the command


def problem(*overrides):
    """The default (no experiment) problem with overrides."""
    return fpid.Problem(fpid.compose(None, list(overrides)))


def test_itae_and_settling_time_of_a_known_signal_with_a_step_at_one_second():
    t = np.linspace(0, 20, 200001)
    error = np.where(t >= 1.0, np.exp(-(t - 1.0) / 0.5), 0.0)  # e = exp(-(t - 1) / tau) after the step
    # int_1^inf t exp(-(t - 1) / tau) dt = tau (1 + tau), and |e| < 2 % from 1 + tau ln 50 on
    assert metrics.itae(t, error) == pytest.approx(0.5 * 1.5, rel=1e-4)
    assert metrics.settling_time(t, error, 1.0) == pytest.approx(1.0 + 0.5 * np.log(50), abs=1e-4)


def test_an_uncontrolled_loop_integrates_t_times_the_command_from_the_step():
    row = problem("sim.step_time=1").evaluate(OFF).iloc[0]
    # e = 0 before 1 s, 1 after: int_1^10 t dt = 49.5, plus the trapezoid over the sample of the jump
    assert row.ITAE == pytest.approx(49.5 + 0.5 * 0.001, rel=1e-12)
    assert row.Ts == 10.0 and row.OS == 0.0 and row.Eu == 0.0


def test_a_later_step_shifts_the_response_and_adds_the_iae_to_the_itae():
    theta = [300, 0.5, 35, 3, 0.45, 1.0]
    at_zero = problem("sim.duration=9").simulate(theta)
    at_one = problem("sim.step_time=1").simulate(theta)
    shift = 1000  # samples in 1 s
    assert np.all(at_one.z.to_numpy()[:shift] == 0.0) and np.all(at_one.u.to_numpy()[:shift] == 0.0)
    np.testing.assert_array_equal(at_one.z.to_numpy()[shift:], at_zero.z.to_numpy())
    np.testing.assert_array_equal(at_one.u.to_numpy()[shift:], at_zero.u.to_numpy())
    early = problem("sim.duration=9").evaluate(theta).iloc[0]
    late = problem("sim.step_time=1").evaluate(theta).iloc[0]
    t, e = at_zero.t.to_numpy(), at_zero.e.to_numpy()
    iae = float(np.sum(0.5 * np.diff(t) * (np.abs(e[1:]) + np.abs(e[:-1]))))
    jump = 0.5 * 0.001 * 1.0 * abs(e[0])  # the trapezoid from the last sample at rest to the step's
    assert late.ITAE == pytest.approx(early.ITAE + iae + jump, rel=1e-9)  # int (s + 1)|e(s)| ds
    assert late.Ts == pytest.approx(early.Ts + 1.0, abs=1e-9)
    assert late.OS == early.OS and late.Eu == pytest.approx(early.Eu, rel=1e-12)


@pytest.mark.parametrize("kick", [False, True])
def test_the_derivative_kick_follows_the_setting_at_a_later_step(kick):
    p = problem("sim.step_time=1", f"controller.derivative_kick={str(kick).lower()}")
    trace = p.simulate([300, 0.5, 35, 3, 0.45, 0.0])
    at_step = trace.ec.to_numpy()[1000]
    c = p.settings.controller
    if kick:  # de/dt of a unit jump through the first-order filter
        assert at_step == pytest.approx(1.0 / (c.derivative_filter + p.settings.sim.dt), rel=1e-12)
    else:  # the jump bypasses de/dt: the plant is still at rest
        assert at_step == 0.0


def test_traces_carry_the_simulation_clock():
    trace = problem("sim.step_time=1").simulate([300, 0.5, 35, 3, 0.45, 1.0])
    assert trace.t.iloc[0] == 0.0 and trace.t.iloc[-1] == pytest.approx(10.0)
    assert trace.r.iloc[999] == 0.0 and trace.r.iloc[1000] == 1.0


def test_the_default_config_steps_at_zero():
    p = problem()
    assert p.settings.sim.step_time == 0.0 and p.stacked.references[0, 0] == 1.0


def test_a_step_after_the_end_is_refused():
    with pytest.raises(ValueError, match="sim.step_time"):
        problem("sim.step_time=10")
    with pytest.raises(ValueError, match="sim.step_time"):
        problem("sim.step_time=1", "sim.staircase=[[0,1],[2,2]]")


def test_the_paper_experiments_baseline_row_is_the_papers(problem):
    base, paper = problem.baseline_metrics, PAPER["fuzzy_pid"]
    assert problem.settings.sim.step_time == 1.0
    for name in ("ITAE", "Ts", "OS", "Eu"):
        assert base[name] == pytest.approx(paper[name], rel=0.05), name
    assert abs(base["Sr"] - paper["Sr"]) <= 0.0005


@pytest.mark.parametrize("stages", ["[[5,2],[0,1]]", "[[0,1],[5,2],[5,3]]"])
def test_a_staircase_out_of_order_or_with_a_repeated_time_is_refused(stages):
    with pytest.raises(ValueError, match=r"sim.staircase\[\d\]: its time .* must come after the stage before"):
        problem(f"sim.staircase={stages}")


def test_a_staircase_ending_at_zero_is_refused():
    with pytest.raises(ValueError, match="final depth"):
        problem("sim.staircase=[[0,1],[5,0]]")
    assert problem("sim.staircase=[[0,0],[5,2]]").stacked.references[0, -1] == 2.0
