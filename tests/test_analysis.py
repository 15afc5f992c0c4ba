"""The analysis commands on hand-made run folders: keys, grouping, catalogues, messages (no process started)."""

from pathlib import Path

import matplotlib.colors
import pandas as pd
import pytest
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


def fake_optimizer_run(directory: Path, experiment: str, optimizer: str, seed: int, budget: int, best_J: float):
    """A run folder as analysis.optimizers reads it: the composed config, a history reaching best_J, its timing."""
    from omegaconf import OmegaConf

    import fpid

    cfg = fpid.compose(experiment, [f"seed={seed}", f"optimizer.budget={budget}"])
    (directory / ".hydra").mkdir(parents=True)
    (directory / ".hydra" / "config.yaml").write_text(OmegaConf.to_yaml(cfg))
    (directory / ".hydra" / "overrides.yaml").write_text(yaml.safe_dump([f"seed={seed}"]))
    history = pd.DataFrame({"optimizer": optimizer, "J": [best_J * 1.5, best_J * 1.1, best_J],
                            "feasible": [True, True, True], "kp0": [300.0, 400.0, 600.0], "ki0": 0.1, "kd0": 50.0,
                            "ke": 2.0, "kec": 0.2, "ku": [0.0, 1.0, 3.0]})
    store.write_table(history, directory / "history.parquet")
    store.write_table(pd.DataFrame({"evaluate_s": [1.0], "ask_tell_s": [0.1]}), directory / "timing.parquet")
    store.write_table(pd.DataFrame({"controller": ["pso_fuzzy_pid"], "J": [best_J]}), directory / "metrics.parquet")


def test_optimizers_never_pool_experiments_or_budgets(tmp_path):
    from analysis.optimizers import groups_of, optimizers

    fake_optimizer_run(tmp_path / "mixed" / "paper", "paper", "pso", 0, 40, 1.1)
    fake_optimizer_run(tmp_path / "mixed" / "robust", "robust", "pso", 0, 30, 1.6)
    fake_optimizer_run(tmp_path / "mixed" / "longer", "paper", "pso", 1, 80, 1.2)
    table = optimizers(tmp_path / "mixed")
    assert sorted((label, len(group)) for label, group in groups_of(table)) == [
        ("paper, budget 40", 1), ("paper, budget 80", 1), ("robust, budget 30", 1)]
    assert table.set_index("experiment")["J*"].to_dict() == {"paper": 1.1, "robust": 1.6}  # each problem its own
    report = (tmp_path / "mixed" / "optimizers" / "report.md").read_text()
    assert "## robust, budget 30" in report and "| pso | 2 |" not in report


def test_optimizers_say_what_j_star_was_judged_against(tmp_path, capsys):
    from analysis.optimizers import optimizers

    fake_optimizer_run(tmp_path / "study" / "0", "paper", "pso", 0, 40, 1.1)
    alone = optimizers(tmp_path / "study")
    assert "best of these 1 runs themselves" in alone["J* judged against"].iloc[0]
    assert "J* is only these runs' own best (no --reference run)" in capsys.readouterr().err
    assert "Warning: J* is not a reference" in (tmp_path / "study" / "optimizers" / "report.md").read_text()
    fake_optimizer_run(tmp_path / "references" / "de", "paper", "de", 1000, 400, 1.0)
    fake_optimizer_run(tmp_path / "references" / "robust", "robust", "de", 1000, 400, 0.5)  # another problem
    judged = optimizers(tmp_path / "study", [tmp_path / "references"])
    assert judged["J*"].iloc[0] == 1.0 and "best of 1 reference runs" in judged["J* judged against"].iloc[0]
    assert "warning" not in capsys.readouterr().err
    assert judged[judged.columns[judged.columns.str.startswith("evaluations to within 1 %")]].isna().all().all()


def test_a_pick_on_a_sweep_folder_says_it_is_one_and_how_to_pick(tmp_path):
    from analysis.pareto import pick

    for seed in ("0", "1"):
        (tmp_path / seed).mkdir()
        store.write_table(pd.DataFrame({"Eu": [1.0]}), tmp_path / seed / "pareto.parquet")
    with pytest.raises(ValueError, match=r"a sweep folder of 2 Pareto runs, not one run; pick from one seed's front, "
                                         r"e\.g\. python -m analysis\.pareto .*/0 --pick Eu=6000"):
        pick(tmp_path, "Eu", 6000.0)


def test_under_a_persistent_wave_settling_is_judged_in_a_band_that_fits_it():
    import numpy as np

    import fpid
    from analysis.robustness import robustness_table
    from fpid.names import PARAMETER_NAMES

    cfg = fpid.compose("paper", ["sim.duration=6"])
    problem = fpid.Problem(cfg)
    pid = problem.baseline.copy()
    pid[PARAMETER_NAMES.index("ku")] = 0.0
    params = pd.DataFrame([problem.baseline, pid], columns=list(PARAMETER_NAMES))
    params.insert(0, "controller", ["fuzzy_pid", "pid"])
    wave = {"amplitude": 20.0, "frequency": 0.5, "noise_std": 0.002}
    table = robustness_table(cfg, params, [1.0], ["gain"], [0.0], wave, [[0.0, 1.0], [3.0, 2.0]])
    disturbed = table[table.scenario == "disturbance"].set_index("controller")
    overrides = ["sim.duration=6", "sim.disturbance.amplitude=20", "sim.disturbance.frequency=0.5",
                 "sim.disturbance.noise_std=0.002"]
    trace = fpid.Problem(fpid.compose("paper", overrides)).simulate(problem.baseline)
    ripple = np.abs(trace.e.to_numpy()[len(trace) - 1 - int(0.2 * (len(trace) - 1)):]).max()
    assert disturbed.settling_band.iloc[0] == pytest.approx(1.5 * ripple) and ripple > 0.02  # beyond the 2 % band
    narrow = fpid.Problem(fpid.compose("paper", overrides)).evaluate(params[list(PARAMETER_NAMES)].to_numpy())
    assert not narrow.stable.iloc[0] and narrow.Ts.iloc[0] == 6.0  # in the 2 % band the baseline never settles
    assert disturbed.loc["fuzzy_pid", "stable"] and disturbed.loc["fuzzy_pid", "Ts"] < 5.0
    assert (table[table.scenario != "disturbance"].settling_band == 0.02).all()


def read_only_command(folder: Path, command: list[str]) -> list[str]:
    """command run with folder read-only: a read-only bind mount in a private mount namespace (root), else chmod."""
    import os
    import shlex
    import shutil
    import subprocess

    if os.geteuid() != 0:
        folder.chmod(0o555)
        return command
    if shutil.which("unshare") is None:
        pytest.skip("no unshare to mount the folder read-only as root")
    probe = subprocess.run(["unshare", "-m", "sh", "-c", f"mount --bind {folder} {folder} && mount -o remount,bind,ro "
                            f"{folder} {folder}"], capture_output=True)
    if probe.returncode != 0:
        pytest.skip(f"cannot mount read-only here: {probe.stderr.decode().strip()}")
    return ["unshare", "-m", "sh", "-c", f"mount --bind {folder} {folder} && mount -o remount,bind,ro {folder} "
            f"{folder} && exec {shlex.join(command)}"]


@pytest.mark.e2e
def test_robustness_on_a_read_only_run_folder_says_so_before_any_work(tmp_path):
    import subprocess
    import sys
    import time

    from omegaconf import OmegaConf

    import fpid
    from fpid.names import PARAMETER_NAMES

    run = tmp_path / "run"
    cfg = fpid.compose("paper", ["sim.duration=2"])
    (run / ".hydra").mkdir(parents=True)
    (run / ".hydra" / "config.yaml").write_text(OmegaConf.to_yaml(cfg))
    params = pd.DataFrame([fpid.Problem(cfg).baseline] * 3, columns=list(PARAMETER_NAMES))
    params.insert(0, "controller", ["pid", "fuzzy_pid", "pso_fuzzy_pid"])
    store.write_table(params, run / "params.parquet")
    store.write_table(params[["controller"]], run / "metrics.parquet")
    command = read_only_command(run, [sys.executable, "-m", "analysis.robustness", str(run)])
    started = time.monotonic()
    result = subprocess.run(command, cwd=Path(__file__).resolve().parents[1], capture_output=True, text=True,
                            timeout=300)
    assert result.returncode == 2, result.stderr[-2000:]
    assert result.stderr.strip().splitlines() == [result.stderr.strip()]  # one line
    assert f"{run}: cannot write there" in result.stderr and "Traceback" not in result.stderr
    assert time.monotonic() - started < 20  # refused before the grid and the envelope are computed
    assert sorted(path.name for path in run.iterdir()) == [".hydra", "metrics.parquet", "params.parquet"]


def test_the_aggregate_line_names_every_file_it_wrote(tmp_path, capsys):
    from analysis.aggregate import main

    fake_run(tmp_path / "0", ["seed=0"], 0.5)
    fake_run(tmp_path / "1", ["seed=1"], 0.6)
    before = {path.name for path in tmp_path.iterdir()}
    main([str(tmp_path)])
    written = capsys.readouterr().out.strip().splitlines()[-1]
    new = {path.name for path in tmp_path.iterdir()} - before
    assert new and all(name in written for name in new)


def test_basins_name_runs_that_end_at_one_point():
    from analysis.optimizers import basins_figure

    study = pd.DataFrame({"optimizer": ["pso", "pso", "ga", "ga", "de"], "kp0": [376.0, 376.0, 376.2, 376.0, 600.0],
                          "ku": [0.0, 0.0, 0.001, 0.0, 3.0]})
    figure = basins_figure([("paper, budget 1530", study)])
    assert [text.get_text() for text in figure.axes[0].texts] == ["4 runs here: pso 2, ga 2"]


def test_the_catalogue_sorts_naturally_shows_overrides_and_lists_damaged_runs(tmp_path, capsys):
    from analysis.runs import main

    for job in (2, 10, 1, 3, 4):
        fake_run(tmp_path / "sweep" / str(job), [f"sim.step={job}", "progress=false", "hydra.job.num=0"], 0.5)
    record = '{"status": "complete", "start": "2026-01-02T03:04:05+0000", "wall_s": 1.0}'
    (tmp_path / "sweep" / "3" / "run.json").write_text(record[:25])  # truncated
    metrics = tmp_path / "sweep" / "4" / "metrics.parquet"
    metrics.write_bytes(metrics.read_bytes()[:100])  # truncated
    main([str(tmp_path), "--all"])
    out, err = capsys.readouterr()
    lines = [line.split()[0] for line in out.splitlines()[1:-1]]
    assert lines == ["sweep/1", "sweep/2", "sweep/3", "sweep/4", "sweep/10"]
    assert "sim.step=10" in out and "progress=false" not in out and "hydra.job.num" not in out
    table = pd.read_parquet(tmp_path / "catalog.parquet").set_index("path")
    assert table.loc["sweep/3", "status"] == "damaged" and table.loc["sweep/3", "damaged"].startswith("run.json:")
    assert table.loc["sweep/4", "status"] == "damaged" and "metrics.parquet: unreadable" in table.loc["sweep/4",
                                                                                                   "damaged"]
    assert table.loc["sweep/10", "pso_fuzzy_pid.ITAE"] == 0.5 and table.loc["sweep/2", "status"] == "complete"
    assert f"{tmp_path / 'sweep' / '3'}: damaged (run.json:" in err and "sweep/4: damaged (metrics.parquet" in err


def test_the_catalogue_says_how_to_print_every_row(tmp_path, capsys):
    from analysis.runs import ROWS, main

    for job in range(ROWS + 3):
        fake_run(tmp_path / str(job), [f"seed={job}"], 0.5)
    main([str(tmp_path)])
    out = capsys.readouterr().out
    assert f"{ROWS + 3} of {ROWS + 3} runs (3 rows not printed: --all prints every row)" in out
    main([str(tmp_path), "--all"])
    out = capsys.readouterr().out
    assert [line.split()[0] for line in out.splitlines()[1:-1]] == [str(job) for job in range(ROWS + 3)]
    assert "not printed" not in out


def test_beyond_four_conditions_each_metric_is_one_panel_with_the_conditions_along_x(tmp_path):
    for job, step in enumerate((0.5, 1, 2, 3, 4, 5)):
        fake_run(tmp_path / str(job), [f"seed={job}", f"sim.step={step}"], 0.5 + job)
    long, _, swept = collect(tmp_path)
    figure = strip_figure(long, swept)
    assert len(figure.axes) == 5  # ITAE, Ts, OS, Eu, Sr
    labels = [label.get_text() for label in figure.axes[-1].get_xticklabels()]
    assert labels[0] == "step=0.5\n(1 run)" and len(labels) == 6


def test_a_target_never_reached_reads_as_a_dash_with_a_plain_header():
    import numpy as np

    from analysis.common import markdown_table
    from analysis.optimizers import summary, target_label

    study = pd.DataFrame({"optimizer": "pso", "best J": [1.2, 1.3, 1.1], "ku": [0.0, 1.0, 3.0], "wall s": 1.0,
                          "ask+tell share (median batch)": 0.01, target_label(1e-2): [np.nan, np.nan, 40.0],
                          target_label(1e-3): [np.nan, np.nan, np.nan]})
    text = markdown_table(summary(study))
    assert "nan" not in text and "| — |" in text and "1+0.01" not in text and "within 1 % of J*" in text
    assert "| 1/3 | 0/3 |" in text
