"""analysis.landscape around the optimum: the feasible intervals it reports end where eq. 7 says they do."""

import numpy as np
import pandas as pd
import pytest
from omegaconf import OmegaConf

from analysis.landscape import landscape
from analysis.readme_tables import DATA
from fpid.names import PARAMETER_NAMES
from fpid.settings.compose import compose


@pytest.fixture(scope="module")
def optimum_run(tmp_path_factory):
    """A run folder holding the paper problem and the best recorded de_cma controller as its tuned row."""
    directory = tmp_path_factory.mktemp("optimum")
    (directory / ".hydra").mkdir()
    OmegaConf.save(compose("paper"), directory / ".hydra" / "config.yaml")
    seeds = pd.read_csv(DATA / "seeds.csv")
    best = seeds.loc[seeds.J.idxmin(), list(PARAMETER_NAMES)]
    pd.DataFrame([{"controller": "pso_fuzzy_pid", **best.to_dict()}]).to_parquet(directory / "params.parquet")
    return directory


def test_each_feasible_interval_ends_at_the_first_infeasible_point(optimum_run, tmp_path, problem, capsys):
    cuts, spread = landscape(optimum_run, tmp_path, points=101, local_points=201, count=200)
    bars = capsys.readouterr().err  # never silent for long: a bar over the slices and one over the spreads
    assert "landscape: slices" in bars and "6/6" in bars and "landscape: Gaussian samples" in bars and "3/3" in bars
    theta = pd.read_parquet(optimum_run / "params.parquet")[list(PARAMETER_NAMES)].to_numpy(float)[0]
    assert problem.evaluate(theta).feasible.iloc[0]
    for index, row in cuts.iterrows():
        low, high = problem.bounds[index]
        for column, sign in (("feasible below (share of range)", -1), ("feasible above (share of range)", 1)):
            reach = round(row[column] / 1e-6)
            if reach == 100:  # the whole window
                continue
            last, past = theta.copy(), theta.copy()
            last[index] += sign * reach * 1e-6 * (high - low)
            past[index] += sign * (reach + 1) * 1e-6 * (high - low)
            assert problem.evaluate(last).feasible.iloc[0], (row.parameter, column)
            outside = not low <= past[index] <= high
            assert outside or not problem.evaluate(past).feasible.iloc[0], (row.parameter, column)
    shares = spread["within 0.1 % of J"].to_numpy()
    assert np.all((0 <= shares) & (shares <= 1)) and shares[0] >= shares[-1]
    assert (tmp_path / "report.md").read_text().startswith("# eq. 7 around the tuned controller")
