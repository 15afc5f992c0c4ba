"""The run-length view: a seed counts at a budget through its shortest run of at least that budget."""

import numpy as np
import pandas as pd

from analysis.run_length import budget_table, run_length_figure, share, target_label


def study() -> pd.DataFrame:
    """de: one long run per seed; pso: a run per budget and seed (a schedule that depends on the budget)."""
    rows = [("de", 0, 400, 30, 250), ("de", 1, 400, 90, np.nan), ("de", 2, 400, 120, 390),
            ("pso", 0, 100, 60, np.nan), ("pso", 1, 100, np.nan, np.nan), ("pso", 2, 100, 80, 95),
            ("pso", 0, 400, 50, 300), ("pso", 1, 400, 100, 400), ("pso", 2, 400, np.nan, np.nan)]
    return pd.DataFrame(rows, columns=["optimizer", "seed", "budget", target_label(1e-2), target_label(1e-3)])


def test_a_long_run_counts_at_a_shorter_budget_by_its_first_evaluations():
    runs = study()[lambda frame: frame.optimizer == "de"]
    assert share(runs, 100, 1e-2) == (2, 3) and share(runs, 100, 1e-3) == (0, 3)
    assert share(runs, 400, 1e-2) == (3, 3) and share(runs, 400, 1e-3) == (2, 3)
    assert share(runs, 500, 1e-3) == (0, 0)  # no run that long


def test_a_run_at_the_budget_is_preferred_to_a_longer_one():
    runs = study()[lambda frame: frame.optimizer == "pso"]
    assert share(runs, 100, 1e-2) == (2, 3) and share(runs, 100, 1e-3) == (1, 3)  # the budget-100 runs
    assert share(runs, 400, 1e-3) == (2, 3)


def test_the_table_reads_hits_within_a_tenth_of_a_percent_then_one_percent():
    table = budget_table(study(), [100, 400]).set_index("optimizer")
    assert table.loc["de", "100"] == "0 (2) of 3" and table.loc["de", "400"] == "2 (3) of 3"
    assert table.loc["pso", "100"] == "1 (2) of 3" and table.loc["pso", "400"] == "2 (2) of 3"


def test_the_figure_has_a_panel_per_target_and_problem():
    figure = run_length_figure([("paper", study()), ("other", study())])
    assert len(figure.axes) == 4
