"""Every optimizer through the one tuning loop: budget, history, best, bit-exact resume, shared Optuna storage."""

import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import optuna
import pandas as pd
import pytest

import fpid
from fpid import store
from tests.interrupting import interrupted_then_resumed

ROOT = Path(__file__).resolve().parents[1]
NAMES = ["pso", "de", "ga", "cmaes", "tpe", "random"]
SIZES = {"pso": "swarm_size", "de": "pop_size", "ga": "pop_size", "tpe": "batch_size", "random": "batch_size",
         "cmaes": "popsize"}


def config(name: str, budget: int = 50, *extra):
    """A short paper problem tuned by optimizer `name` in batches of 8."""
    return fpid.compose("paper", [f"optimizer={name}", f"optimizer.budget={budget}", f"optimizer.{SIZES[name]}=8",
                                  "sim.duration=2", "workers=1", "seed=4", *extra])


@pytest.mark.parametrize("name", NAMES)
def test_each_optimizer_spends_exactly_its_budget_and_reports_its_best(name):
    result = fpid.tune(config(name))
    history = result.history
    assert len(history) == 50 and history.evaluation.tolist() == list(range(50))
    assert (history.optimizer == name).all()
    assert result.best_J == history.J.min()
    np.testing.assert_array_equal(result.best_theta, history.loc[history.J.idxmin(), list(fpid.Problem.names)])
    lower, upper = fpid.Problem(config(name)).bounds.T
    X = history[list(fpid.Problem.names)].to_numpy()
    assert np.all((X >= lower) & (X <= upper))
    assert {"iteration", "evaluate_s", "ask_tell_s"} <= set(result.timing.columns)


@pytest.mark.parametrize("name", NAMES)
def test_the_same_seed_gives_the_same_history(name):
    first, second = fpid.tune(config(name, 24)), fpid.tune(config(name, 24))
    pd.testing.assert_frame_equal(first.history, second.history)


@pytest.mark.parametrize("name", NAMES)
def test_an_interrupted_run_resumes_bit_for_bit(tmp_path, name):
    straight, resumed, saved = interrupted_then_resumed(config(name), tmp_path, 24)  # after three batches of 8
    assert 24 <= saved < 50
    pd.testing.assert_frame_equal(resumed.history, straight.history)
    np.testing.assert_array_equal(resumed.best_theta, straight.best_theta)


def test_feasibility_first_keeps_a_feasible_best():
    result = fpid.tune(config("de", 50, "optimizer.constraints=feasibility_first"))
    if result.history.feasible.any():
        best = result.history.loc[result.history.J == result.best_J].iloc[0]
        assert best.feasible


def test_cmaes_refuses_feasibility_first():
    with pytest.raises(ValueError, match="optimizer.constraints: cmaes supports only penalty"):
        fpid.Problem(config("cmaes", 50, "optimizer.constraints=feasibility_first"))


def test_an_old_pickle_checkpoint_is_refused(tmp_path):
    (tmp_path / "checkpoint.pkl").write_bytes(b"\x80\x04K\x01.")
    with pytest.raises(store.RunFileError, match="never read"):
        store.read_checkpoint(tmp_path)


@pytest.mark.e2e
@pytest.mark.parametrize("old, new", [("pso.swarm_size=40", "optimizer.swarm_size"),
                                      ("pso.bounds.kp0=[1,2]", "bounds.kp0"),
                                      ("pso.iterations=9", "optimizer.budget"), ("pso.selection=penalty",
                                                                                 "optimizer.constraints")])
def test_an_old_key_names_the_new_one(old, new):
    with pytest.raises(ValueError, match=f"moved to {new}"):
        fpid.compose("paper", [old])
    result = subprocess.run([sys.executable, "-m", "fpid.run", "+experiment=paper", old], cwd=ROOT,
                            capture_output=True, text=True, timeout=60)
    assert result.returncode == 2 and result.stderr.strip() == f"fpid: error: {old.split('=')[0]}: " \
        + result.stderr.split(": ", 3)[3].strip() and new in result.stderr


@pytest.mark.e2e
def test_two_processes_share_one_sqlite_study(tmp_path):
    url = f"sqlite:///{tmp_path / 'study.db'}"
    command = [sys.executable, "-m", "fpid.run", "+experiment=paper", "optimizer=tpe", "optimizer.budget=40",
               "optimizer.batch_size=8", f"optimizer.storage={url}", "optimizer.study_name=shared", "sim.duration=2",
               "workers=1", "progress=false"]
    jobs = [subprocess.Popen([*command, f"seed={seed}", f"hydra.run.dir={tmp_path / str(seed)}"], cwd=ROOT,
                             stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True) for seed in (0, 1)]
    for job in jobs:
        _, stderr = job.communicate(timeout=300)
        assert job.returncode == 0, stderr[-2000:]
    study = optuna.load_study(study_name="shared", storage=url)
    complete = [trial for trial in study.trials if trial.state == optuna.trial.TrialState.COMPLETE]
    assert len(complete) == 80
    for seed in (0, 1):
        history = pd.read_parquet(tmp_path / str(seed) / "history.parquet")
        assert len(history) == 40
    values = sorted(trial.value for trial in complete)
    both = pd.concat([pd.read_parquet(tmp_path / str(seed) / "history.parquet") for seed in (0, 1)])
    np.testing.assert_allclose(sorted(both.J), values)  # every trial of the study is one process's evaluation


@pytest.mark.e2e
def test_the_optimizer_study_report(tmp_path):
    command = [sys.executable, "-m", "fpid.run", "-m", "+experiment=paper", "optimizer=pso,random", "seed=0,1",
               "optimizer.budget=40", "sim.duration=2", "figures=false", "traces=false", "progress=false",
               f"hydra.sweep.dir={tmp_path / 'study'}"]
    result = subprocess.run(command, cwd=ROOT, capture_output=True, text=True, timeout=300)
    assert result.returncode == 0, result.stderr[-2000:]
    reference = [sys.executable, "-m", "fpid.run", "+experiment=paper", "optimizer.budget=200", "sim.duration=2",
                 "figures=false", "traces=false", "progress=false", f"hydra.run.dir={tmp_path / 'reference' / 'pso'}"]
    assert subprocess.run(reference, cwd=ROOT, capture_output=True, timeout=300).returncode == 0
    from analysis.optimizers import optimizers, target_label

    table = optimizers(tmp_path / "study", [tmp_path / "reference"])
    assert sorted(table.optimizer) == ["pso", "pso", "random", "random"] and (table.budget == 40).all()
    star = min(table["best J"].min(), pd.read_parquet(tmp_path / "study" / "optimizers" / "references.parquet")
               ["best J"].min())
    for _, row in table.iterrows():  # a run reaches J*(1 + gap) exactly when its best J is that good
        assert np.isnan(row[target_label(1e-3)]) == (row["best J"] > star * (1 + 1e-3))
    out = tmp_path / "study" / "optimizers"
    for name in ("optimizers.parquet", "report.md", "ecdf.png", "best_j.png", "basins.png"):
        assert (out / name).is_file(), name
    assert f"J* = {star:.6f}" in (out / "report.md").read_text()


@pytest.mark.e2e
def test_the_trials_a_killed_process_left_running_are_failed_by_the_next_process_of_the_study(tmp_path):
    """On this host a later process of the study (the killed run resumed, or any other) sees the owner is gone."""
    url = f"sqlite:///{tmp_path / 'study.db'}"

    def command(budget: int, folder: str) -> list[str]:
        return [sys.executable, "-m", "fpid.run", "+experiment=paper", "optimizer=tpe", f"optimizer.budget={budget}",
                "optimizer.batch_size=15", f"optimizer.storage={url}", "optimizer.study_name=shared",
                "sim.duration=3", "workers=1", "progress=false", "figures=false", "traces=false",
                f"hydra.run.dir={tmp_path / folder}"]

    process = subprocess.Popen(command(3000, "killed"), cwd=ROOT, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
                               text=True)
    running = optuna.trial.TrialState.RUNNING
    deadline = time.monotonic() + 120

    def running_trials() -> list:
        try:
            return optuna.load_study(study_name="shared", storage=url).get_trials(states=(running,))
        except Exception:  # the study's tables are not there yet, or the stopped process holds the lock
            return []

    while True:  # stopped (SIGSTOP) where it holds running trials of its own, then killed
        assert time.monotonic() < deadline and process.poll() is None
        if running_trials():  # asking a batch (its trials are created one by one) or evaluating it
            process.send_signal(signal.SIGSTOP)
            if any("fpid_owner" in trial.user_attrs for trial in running_trials()):
                break
            process.send_signal(signal.SIGCONT)
        time.sleep(0.05)
    process.kill()
    process.wait(timeout=60)
    left = optuna.load_study(study_name="shared", storage=url).get_trials(states=(running,))
    orphans = {trial.number for trial in left if "fpid_owner" in trial.user_attrs}
    unowned = {trial.number for trial in left} - orphans  # killed in the ms between a trial's creation and its owner
    assert orphans and len(unowned) <= 1  # the killed process was asking or evaluating a batch
    resumed = subprocess.run(command(15, "next"), cwd=ROOT, capture_output=True, text=True, timeout=300)
    assert resumed.returncode == 0, resumed.stderr[-2000:]
    assert f"{len(orphans)} trials of study shared were left running by a process that is gone: marked failed" \
        in resumed.stderr
    study = optuna.load_study(study_name="shared", storage=url)
    assert {trial.number for trial in study.get_trials(states=(running,))} == unowned
    assert {trial.number for trial in study.get_trials(states=(optuna.trial.TrialState.FAIL,))} == orphans
