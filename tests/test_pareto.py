"""Multi-objective runs: a non-dominated, feasible front; hypervolume on known sets; --pick round trip; seeds."""

import subprocess
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

import fpid
from fpid.problem import pareto

pytestmark = pytest.mark.e2e  # every test here starts the app or a sweep

ROOT = Path(__file__).resolve().parents[1]
SMALL = ["optimizer.budget=160", "optimizer.pop_size=16", "sim.duration=3", "progress=false", "traces=false"]


def app(*overrides):
    """python -m fpid.run with overrides; the finished process."""
    result = subprocess.run([sys.executable, "-m", "fpid.run", *overrides], cwd=ROOT, capture_output=True, text=True,
                            timeout=300)
    assert result.returncode == 0, result.stderr[-3000:]
    return result


@pytest.fixture(scope="module")
def front_run(tmp_path_factory):
    directory = tmp_path_factory.mktemp("pareto") / "run"
    app("+experiment=pareto", *SMALL, f"hydra.run.dir={directory}")
    return directory


def test_hypervolume_of_known_sets():
    assert pareto.hypervolume(np.array([[0.5, 1.0], [1.0, 0.5]])) == pytest.approx(0.75)  # 0.5 + 0.5 - 0.25
    assert pareto.hypervolume(np.array([[1.0, 1.0, 1.0]])) == pytest.approx(0.125)
    assert pareto.hypervolume(np.array([[2.0, 0.1]])) == 0.0  # beyond the reference point


def test_nondominated_keeps_exactly_the_undominated_points():
    F = np.array([[1, 5], [2, 3], [3, 4], [4, 1], [2, 3.5]], dtype=float)
    assert pareto.nondominated(F).tolist() == [0, 1, 3]


def test_the_written_front_is_feasible_and_non_dominated(front_run):
    front = pd.read_parquet(front_run / "pareto.parquet")
    problem = fpid.Problem(fpid.compose("pareto", [o for o in SMALL if o.startswith("sim.")]))
    assert len(front) >= 2
    assert np.all(problem.constraints(front) <= 0.0)  # G <= 0: OS within 0.02, Sr within its limit
    F = front[["ITAE", "Eu"]].to_numpy()
    for i, point in enumerate(F):
        others = np.delete(F, i, axis=0)
        assert not np.any(np.all(others <= point, axis=1) & np.any(others < point, axis=1))
    history = pd.read_parquet(front_run / "history.parquet")
    assert np.all(np.diff(history.groupby("iteration").hypervolume.first().to_numpy()) >= -1e-12)
    assert (front_run / "figures" / "pareto.png").is_file() and (front_run / "figures" / "pareto_steps.png").is_file()


def test_a_picked_design_is_evaluated_untuned_and_equals_its_front_point(front_run, tmp_path):
    result = subprocess.run([sys.executable, "-m", "analysis.pareto", str(front_run), "--pick", "Eu=6000", "--force"],
                            cwd=ROOT, capture_output=True, text=True, timeout=120)
    assert result.returncode == 0, result.stderr
    front = pd.read_parquet(front_run / "pareto.parquet")
    chosen = front.loc[(front.Eu - 6000).abs().idxmin()]
    again = tmp_path / "again"
    evaluated = app("--config-dir", str(front_run / "picked"), "+experiment=picked", "progress=false", "figures=false",
                    "traces=false", f"hydra.run.dir={again}")
    rows = pd.read_parquet(again / "metrics.parquet").set_index("controller")
    for name in ("ITAE", "Ts", "OS", "Eu", "Sr", "TV", "J"):
        assert rows.loc["pso_fuzzy_pid", name] == chosen[name], name
    source = pd.read_parquet(front_run / "metrics.parquet").set_index("controller")
    assert rows.loc["fuzzy_pid", "J"] == source.loc["fuzzy_pid", "J"]  # normalised by the run's own baseline
    params = pd.read_parquet(again / "params.parquet").set_index("controller").loc["pso_fuzzy_pid"]
    assert params.to_dict() == chosen[list(params.index)].to_dict()
    assert len(pd.read_parquet(again / "history.parquet")) == 0  # nothing tuned
    assert "this run vs recorded" in evaluated.stdout and "paper PSO" not in evaluated.stdout


def test_a_pick_refuses_to_replace_an_earlier_one_and_says_when_it_is_outside_the_front(front_run):
    from analysis.pareto import pick

    first = pick(front_run, "Eu", 6000.0, force=True)[1].read_text()
    with pytest.raises(ValueError, match="an earlier pick is there; give --force"):
        pick(front_run, "Eu", 1e5)
    assert (front_run / "picked" / "experiment" / "picked.yaml").read_text() == first
    chosen, _, outside = pick(front_run, "Eu", 1e5, force=True)
    front = pd.read_parquet(front_run / "pareto.parquet")
    assert chosen.Eu == front.Eu.max() and "Eu = 100000 is outside the front" in outside
    assert pick(front_run, "Eu", float(front.Eu.median()), force=True)[2] is None


def test_a_bad_pick_is_one_line():
    result = subprocess.run([sys.executable, "-m", "analysis.pareto", ".", "--pick", "Energy=1"], cwd=ROOT,
                            capture_output=True, text=True, timeout=60)
    assert result.returncode == 2 and len(result.stderr.strip().splitlines()) == 1 and "--pick" in result.stderr


def test_fronts_across_seeds(tmp_path):
    sweep = tmp_path / "seeds"
    app("-m", "+experiment=pareto", *SMALL, "figures=false", "seed=0,1", f"hydra.sweep.dir={sweep}")
    from analysis.pareto import compare_seeds

    table = compare_seeds(sweep)
    assert len(table) == 2 and (table.hypervolume > 0).all()
    assert ((table["attains union front"] > 0) & (table["attains union front"] <= 1)).all()
    assert (sweep / "pareto" / "report.md").read_text().startswith("# Pareto fronts across seeds")


def test_objectives_are_validated():
    with pytest.raises(ValueError, match="optimizer.objectives"):
        fpid.Problem(fpid.compose("pareto", ["optimizer.objectives=[ITAE,Energy]"]))
