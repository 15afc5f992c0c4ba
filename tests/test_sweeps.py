"""Multirun sweeps through the joblib and submitit_local launchers, and the analysis commands."""

import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import yaml

from analysis.aggregate import aggregate
from analysis.robustness import robustness
from fpid import store

pytestmark = pytest.mark.e2e  # every test here starts the app or a sweep

ROOT = Path(__file__).resolve().parents[1]
SMALL = ["optimizer.budget=12", "optimizer.swarm_size=4", "progress=false"]


def sweep(launcher: str, directory: Path, *overrides):
    """A two-seed multirun through a launcher; its sweep directory."""
    command = [sys.executable, "-m", "fpid.run", "-m", "+experiment=paper", "seed=0,1", *SMALL, *overrides,
               f"hydra/launcher={launcher}", f"hydra.sweep.dir={directory}"]
    result = subprocess.run(command, cwd=ROOT, capture_output=True, text=True, timeout=600)
    assert result.returncode == 0, result.stderr[-3000:]
    return directory


@pytest.mark.parametrize("launcher", ["joblib", "submitit_local"])
def test_two_job_sweep_through_a_launcher(tmp_path, launcher):
    directory = sweep(launcher, tmp_path / launcher)
    runs = sorted(path.parent for path in directory.rglob("metrics.parquet"))
    assert len(runs) == 2
    params = [pd.read_parquet(run / "params.parquet") for run in runs]
    assert not params[0].equals(params[1])  # two seeds, two tunings
    table = aggregate(directory)
    assert set(table.controller) == {"pid", "fuzzy_pid", "pso_fuzzy_pid"}
    assert (table.n == 2).all()
    assert (directory / "report.md").is_file() and (directory / "convergence_band.png").is_file()
    assert "paper fuzzy_pid" in (directory / "report.md").read_text()  # the paper's own condition


def fake_run(directory: Path, overrides: list[str], itae: float, ts: float):
    """A run directory with hand-made metrics and history."""
    (directory / ".hydra").mkdir(parents=True)
    (directory / ".hydra" / "overrides.yaml").write_text(yaml.safe_dump(overrides))
    metrics = pd.DataFrame({"controller": ["fuzzy_pid", "pso_fuzzy_pid"], "ITAE": [1.0, itae], "Ts": [2.0, ts],
                            "OS": [0.1, 0.01], "Eu": [100.0, 99.0], "Sr": [0.0, 0.0], "J": [2.0, 1.0],
                            "feasible": [True, True]})
    store.write_table(metrics, directory / "metrics.parquet")
    history = pd.DataFrame({"iteration": [0, 0, 1, 1], "particle": [0, 1, 0, 1], "J": [3.0, 2.0, 1.5, 2.5]})
    store.write_table(history, directory / "history.parquet")


def test_aggregate_on_synthetic_runs_with_known_means(tmp_path):
    values = {0.5: [0.2, 0.4, 0.9], 2.0: [1.0, 2.0, 6.0]}
    job = 0
    for step, itaes in values.items():
        for seed, itae in enumerate(itaes):
            resumed = ["resume=true"] if job == 1 else []
            fake_run(tmp_path / str(job), [f"seed={seed}", f"sim.step={step}", *resumed], itae, ts=step * 10 + seed)
            job += 1
    table = aggregate(tmp_path)
    assert "sim.step" in table.columns and "seed" not in table.columns and "resume" not in table.columns
    for step, itaes in values.items():
        row = table[(table["sim.step"] == step) & (table.controller == "pso_fuzzy_pid") & (table.metric == "ITAE")]
        assert len(row) == 1
        row = row.iloc[0]
        assert row["mean"] == pytest.approx(np.mean(itaes))
        assert row["std"] == pytest.approx(np.std(itaes, ddof=1))
        assert (row["min"], row["max"], row["n"]) == (min(itaes), max(itaes), 3)
    ts = table[(table["sim.step"] == 2.0) & (table.controller == "pso_fuzzy_pid") & (table.metric == "Ts")].iloc[0]
    assert ts["mean"] == pytest.approx(21.0)
    report = (tmp_path / "report.md").read_text()
    assert "paper fuzzy_pid" not in report  # no config says these are the paper's condition


def test_aggregate_shows_no_spread_for_one_run(tmp_path):
    fake_run(tmp_path / "0", ["seed=0", "sim.step=2"], 0.5, 1.0)
    fake_run(tmp_path / "1", ["seed=0", "sim.step=3"], 0.7, 1.0)
    aggregate(tmp_path)
    report = (tmp_path / "report.md").read_text()
    tables = report.split("\n\n", 2)[2]  # below the heading and the explanation
    assert "±" not in tables and "| 0.5 |" in tables


def test_aggregate_on_a_single_run_is_refused_and_writes_nothing(tmp_path):
    fake_run(tmp_path / "0", ["seed=0"], 0.5, 1.0)
    before = sorted(path.name for path in (tmp_path / "0").iterdir())
    with pytest.raises(store.RunFileError, match="one run, not a sweep"):
        aggregate(tmp_path / "0")
    assert sorted(path.name for path in (tmp_path / "0").iterdir()) == before


def test_aggregate_names_a_missing_file(tmp_path):
    fake_run(tmp_path / "0", ["seed=0"], 0.5, 1.0)
    (tmp_path / "0" / "history.parquet").unlink()
    with pytest.raises(store.RunFileError, match="history.parquet"):
        aggregate(tmp_path)


SMALL_ENVELOPE = {"envelope_deviations": (-0.3, 0.3), "envelope_steps": (1.0,)}  # 8 cells, not 625


@pytest.fixture(scope="module")
def one_run(tmp_path_factory):
    directory = tmp_path_factory.mktemp("robust") / "run"
    command = [sys.executable, "-m", "fpid.run", "+experiment=paper", *SMALL, f"hydra.run.dir={directory}"]
    result = subprocess.run(command, cwd=ROOT, capture_output=True, text=True, timeout=300)
    assert result.returncode == 0, result.stderr[-3000:]
    return directory


def test_robustness_at_the_nominal_point_equals_the_run(one_run):
    table = robustness(one_run, steps=(0.5, 1.0), parameters=("gain", "den_s3"), deviations=(-0.3, 0.0, 0.3),
                       **SMALL_ENVELOPE)
    run = store.read_table(one_run / "metrics.parquet").set_index("controller")
    nominal = table[(table.scenario == "grid") & (table.step == 1.0) & (table.deviation == 0.0)]
    for _, row in nominal.iterrows():
        for metric in ("ITAE", "Ts", "OS", "Eu", "Sr"):
            assert row[metric] == run.loc[row.controller, metric]
    assert {"disturbance", "staircase"} <= set(table.scenario)
    assert list(table.columns[:5]) == ["scenario", "controller", "step", "parameter", "deviation"]
    report = (one_run / "robustness" / "report.md").read_text()
    assert "Does the fuzzy layer earn its place?" in report and "PSO plain PID" in report
    assert (one_run / "robustness" / "deviation.png").is_file()


def test_robustness_command_line(one_run):
    command = [sys.executable, "-m", "analysis.robustness", str(one_run), "--steps", "1", "2",
               "--deviations", "-0.1", "0", "0.1", "--parameters", "gain", "--envelope-deviations", "-0.3", "0.3",
               "--envelope-steps", "1", "5"]
    result = subprocess.run(command, cwd=ROOT, capture_output=True, text=True, timeout=300)
    assert result.returncode == 0, result.stderr[-2000:]
    table = pd.read_parquet(one_run / "robustness" / "robustness.parquet")
    assert sorted(table[table.scenario == "grid"].step.unique()) == [1.0, 2.0]
    assert sorted(table.deviation.unique()) == [-0.1, 0.0, 0.1]
    written = result.stdout.strip().splitlines()[-1]
    for path in (one_run / "robustness").iterdir():  # the closing line names every file written
        assert path.name in written, path.name


def test_open_choices_writes_one_row_per_alternative(tmp_path, monkeypatch):
    from analysis import open_choices

    monkeypatch.setattr(open_choices, "CHOICES", {"controller.u_max": ["200", "300"]})
    open_choices.main([str(tmp_path), "--seed", "1"])
    table = pd.read_parquet(tmp_path / "open_choices.parquet")
    assert table.value.tolist() == ["paper experiment", "200", "300"]
    assert table["base Sr"].iloc[2] < table["base Sr"].iloc[1]  # a wider rudder limit saturates less
    assert table["feasible under"].iloc[0] == "energy and saturation"
    assert (tmp_path / "report.md").read_text().startswith("# How much")


def robustness_command(run_dir, *arguments):
    """python -m analysis.robustness RUN_DIR arguments; the finished process."""
    command = [sys.executable, "-m", "analysis.robustness", str(run_dir), *arguments]
    return subprocess.run(command, cwd=ROOT, capture_output=True, text=True, timeout=300)


@pytest.mark.parametrize("arguments, key", [(["--deviations", "30"], "--deviations"),
                                            (["--parameters", "foo"], "--parameters"),
                                            (["--parameters", "den_s1"], "--parameters")])
def test_robustness_refuses_bad_arguments_in_one_line_and_writes_nothing(tmp_path, one_run, arguments, key):
    copy = tmp_path / "run"
    shutil.copytree(one_run, copy, ignore=shutil.ignore_patterns("robustness"))
    result = robustness_command(copy, *arguments)
    assert result.returncode == 2
    assert len(result.stderr.strip().splitlines()) == 1 and key in result.stderr
    assert not (copy / "robustness").exists() and not list(copy.glob(".robustness.*"))


def test_robustness_always_holds_the_nominal_point(one_run):
    table = robustness(one_run, steps=(2.0,), parameters=("gain",), deviations=(-0.1, 0.1), **SMALL_ENVELOPE)
    grid = table[table.scenario == "grid"]
    assert sorted(grid.step.unique()) == [1.0, 2.0] and sorted(grid.deviation.unique()) == [-0.1, 0.0, 0.1]
    assert "## Nominal point (step 1 m, no deviation)" in (one_run / "robustness" / "report.md").read_text()
    nominal = grid[(grid.step == 1.0) & (grid.deviation == 0.0)]
    assert len(nominal) == 3 and nominal.ITAE.notna().all()


def test_robustness_of_a_staircase_run_varies_the_step(tmp_path, one_run):
    copy = tmp_path / "stairs"
    shutil.copytree(one_run, copy, ignore=shutil.ignore_patterns("robustness"))
    config = yaml.safe_load((copy / ".hydra" / "config.yaml").read_text())
    config["sim"].update(staircase=[[0, 1], [4, 2]], step_time=0.0)
    (copy / ".hydra" / "config.yaml").write_text(yaml.safe_dump(config))
    table = robustness(copy, steps=(0.5, 2.0), parameters=("gain",), deviations=(0.0,), **SMALL_ENVELOPE)
    itae = table[(table.scenario == "grid") & (table.controller == "fuzzy_pid")].set_index("step").ITAE
    assert itae[0.5] < itae[1.0] < itae[2.0]


def test_robustness_on_a_sweep_folder_says_so(tmp_path, one_run):
    shutil.copytree(one_run, tmp_path / "sweep" / "0", ignore=shutil.ignore_patterns("robustness"))
    result = robustness_command(tmp_path / "sweep")
    assert result.returncode == 2 and "a sweep folder of 1 runs" in result.stderr


def test_aggregate_over_two_different_sweeps_groups_each(tmp_path):
    fake_run(tmp_path / "a" / "0", ["seed=0", "sim.step=2"], 0.5, 1.0)
    fake_run(tmp_path / "a" / "1", ["seed=0", "sim.step=3"], 0.6, 1.0)
    fake_run(tmp_path / "b" / "0", ["seed=0", "plant.deviation.gain=-0.2"], 0.7, 1.0)
    table = aggregate(tmp_path)
    tuned = table[(table.controller == "pso_fuzzy_pid") & (table.metric == "ITAE")]
    assert len(tuned) == 3 and sorted(tuned["mean"]) == [0.5, 0.6, 0.7]
    assert set(tuned["sim.step"]) == {"2.0", "3.0", "(not set)"}
    assert pd.read_parquet(tmp_path / "aggregate.parquet").shape[0] == len(table)


def test_aggregate_names_jobs_that_left_no_results(tmp_path, capsys):
    fake_run(tmp_path / "0", ["seed=0"], 0.5, 1.0)
    fake_run(tmp_path / "1", ["seed=1"], 0.6, 1.0)
    (tmp_path / "2" / ".hydra").mkdir(parents=True)
    (tmp_path / "2" / ".hydra" / "config.yaml").write_text("seed: 2\n")
    (tmp_path / "2" / "checkpoint.json").write_text("{}")
    aggregate(tmp_path)
    assert "2: no metrics.parquet (interrupted); left out" in capsys.readouterr().err


def test_aggregate_figures_never_pool_conditions(tmp_path):
    from analysis.aggregate import collect, convergence_band_figure, strip_figure

    for job, step in enumerate((2, 2, 3)):
        fake_run(tmp_path / str(job), [f"seed={job}", f"sim.step={step}"], 0.5 + job, 1.0)
    long, curves, swept = collect(tmp_path)
    assert len(strip_figure(long, swept).axes) == 2 * 5  # a row of five metrics per condition
    labels = [line.get_label() for line in convergence_band_figure(curves, swept).axes[0].get_lines()]
    assert labels == ["sim.step=2.0 (2 runs)", "sim.step=3.0 (1 run)"]
