"""The analysis commands on hand-made run folders: keys, grouping, catalogues, messages (no process started)."""

from pathlib import Path

import matplotlib.colors
import pandas as pd
import yaml

from analysis.aggregate import aggregate, collect, strip_figure
from fpid import store


def fake_run(directory: Path, overrides: list[str], itae: float, stable: bool = True, config: dict | None = None):
    """A run directory with hand-made metrics (with a stability verdict), history and overrides."""
    (directory / ".hydra").mkdir(parents=True)
    (directory / ".hydra" / "overrides.yaml").write_text(yaml.safe_dump(overrides))
    (directory / ".hydra" / "config.yaml").write_text(yaml.safe_dump(config or {"seed": 0}))
    metrics = pd.DataFrame({"controller": ["fuzzy_pid", "pso_fuzzy_pid"], "ITAE": [1.0, itae], "Ts": [2.0, 1.0],
                            "OS": [0.1, 0.01], "Eu": [100.0, 99.0], "Sr": [0.0, 0.0], "TV": [5.0, 4.0],
                            "stable": [True, stable], "J": [2.0, 1.0], "feasible": [True, stable]})
    store.write_table(metrics, directory / "metrics.parquet")
    history = pd.DataFrame({"iteration": [0, 0, 1, 1], "particle": [0, 1, 0, 1], "J": [3.0, 2.0, 1.5, 2.5]})
    store.write_table(history, directory / "history.parquet")


def red_crosses(figure) -> int:
    """How many points the figure marks with a red x (not stable)."""
    red = matplotlib.colors.to_rgba("red")
    count = 0
    for axis in figure.axes:
        for collection in axis.collections:
            colours = collection.get_facecolors()
            if len(colours) and tuple(colours[0]) == red:
                count += len(collection.get_offsets())
    return count


def two_sweeps_with_the_same_job_numbers(root: Path) -> None:
    """Sweeps a and b, each of jobs 0 and 1 over seed=0,1; only a/0's tuned controller is not stable."""
    for sweep in ("a", "b"):
        for job in (0, 1):
            fake_run(root / sweep / str(job), [f"seed={job}"], 0.5 + job, stable=(sweep, job) != ("a", 0))


def test_aggregate_counts_runs_of_several_sweeps_by_their_path(tmp_path):
    two_sweeps_with_the_same_job_numbers(tmp_path)
    table = aggregate(tmp_path)
    assert (table.n == 4).all()
    assert (tmp_path / "report.md").read_text().startswith("# Sweep aggregate (4 runs)")


def test_aggregate_gives_each_run_its_own_stability_verdict(tmp_path):
    two_sweeps_with_the_same_job_numbers(tmp_path)
    long, _, swept = collect(tmp_path)
    assert sorted(long.run.unique()) == ["a/0", "a/1", "b/0", "b/1"]
    assert red_crosses(strip_figure(long, swept)) == 5  # a/0's tuned controller in each of the five metric panels
