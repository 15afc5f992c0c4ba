"""What the run figures and the console call things: who tuned the tuned row, which measure converges, which command."""

import numpy as np
import pandas as pd

import fpid
from fpid.settings.settings import Settings
from fpid.store import figures
from fpid.store.captions import captions, console_names


def settings_of(experiment: str, *overrides: str) -> Settings:
    """The validated settings of an experiment."""
    return Settings.parse(fpid.compose(experiment, list(overrides)))


def legend_texts(figure) -> list[str]:
    """The legend entries of a figure's first axes."""
    return [text.get_text() for text in figure.axes[0].get_legend().get_texts()]


def traces_of(problem, names) -> dict[str, pd.DataFrame]:
    """The baseline's trace under several controller keys."""
    trace = problem.simulate(problem.baseline)
    return {name: trace for name in names}


def test_a_pareto_pick_is_not_called_a_pso_result():
    settings = settings_of("pareto")
    labels = captions(settings, np.zeros(3)).labels
    assert "PSO" not in labels["pso_fuzzy_pid"] and "NSGA-II" in labels["pso_fuzzy_pid"]
    assert console_names(settings) == {"pso_fuzzy_pid": "nsga2_pick"}
    assert console_names(settings_of("paper")) == {}
    assert captions(settings_of("paper", "optimizer=cmaes"), np.zeros(3)).labels["pso_fuzzy_pid"] == "CMA-ES fuzzy PID"


def test_a_pareto_run_converges_in_hypervolume():
    history = pd.DataFrame({"optimizer": "nsga2", "J": [1.5, 1.2, 1.4, 1.3], "hypervolume": [0.2, 0.5, 0.4, 0.7]})
    figure = figures.convergence_figure(history, captions(settings_of("pareto"), np.zeros(3)))
    np.testing.assert_array_equal(figure.axes[0].get_lines()[0].get_ydata(), [0.2, 0.5, 0.5, 0.7])
    assert "hypervolume" in figure.axes[0].get_ylabel()


def test_a_robust_run_says_its_j_is_the_cvar_and_shows_the_shaped_command():
    problem = fpid.Problem(fpid.compose("robust", ["sim.duration=3"]))
    said = captions(problem.settings, problem.stacked.commands[0])
    assert "CVaR over the worst 20 % of 25 conditions" in said.measure_title
    assert "CVaR" in said.labels["pso_fuzzy_pid"]
    figure = figures.traces_figure(traces_of(problem, ["fuzzy_pid", "pso_fuzzy_pid", "nominal_pso_fuzzy_pid"]), said)
    lines = {line.get_label(): line for line in figure.axes[0].get_lines()}
    shaped = lines["shaped command (rate limit 2 m/s): what the controller tracks"].get_ydata()
    np.testing.assert_array_equal(shaped, problem.stacked.commands[0])
    step = lines["step command (what ITAE, Ts, OS measure)"].get_ydata()
    assert step.max() == 1.0 and shaped[1200] < step[1200]  # 0.2 s after the step the ramp is at 0.4 m
    styles = [(line.get_linestyle(), line.get_linewidth()) for line in figure.axes[0].get_lines()[:3]]
    assert len(set(styles)) == 3  # lines that coincide stay distinguishable


def test_an_unshaped_run_draws_one_command(problem):
    said = captions(problem.settings, problem.stacked.commands[0])
    assert said.shaped is None
    figure = figures.traces_figure(traces_of(problem, ["pid", "fuzzy_pid"]), said)
    assert legend_texts(figure)[-1] == "command"


def test_the_paper_condition_message_says_each_thing_once():
    from fpid.store.report import comparison_table, paper_condition

    metrics = pd.DataFrame({"controller": ["fuzzy_pid", "pso_fuzzy_pid"], "ITAE": [1.0, 0.5], "Ts": [2.0, 1.0],
                            "OS": [0.1, 0.01], "Eu": [100.0, 99.0], "Sr": [0.0, 0.0], "TV": [5.0, 4.0],
                            "feasible": [True, True]})
    line = [text for text in comparison_table(metrics, condition=paper_condition(settings_of("paper", "sim.step=0.5")))
            .splitlines() if text.startswith("paper's values not shown")][0]
    assert line.count("0.5 m step") == 1 and line.count(" 1 m ") == 1  # the paper's step named once
