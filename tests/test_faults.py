"""Bad input, interrupts and resume, dying workers, damaged run files, no NaN ever."""

import json
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

import fpid
from fpid import store
from fpid.problem.problem import Problem
from fpid.tuning import pool as pool_module
from fpid.tuning.pool import WorkerError, WorkerPool
from tests.processes import alive, descendants

ROOT = Path(__file__).resolve().parents[1]
BAD = [
    ("sim.dt=-1", "sim.dt"), ("sim.dt=nan", "sim.dt"), ("sim.dt=abc", "sim.dt"),
    ("sim.duration=0", "sim.duration"), ("sim.duration=0.0001", "sim.duration"),
    ("sim.step=0", "sim.step"), ("sim.step=inf", "sim.step"),
    ("optimizer.swarm_size=0", "optimizer.swarm_size"), ("optimizer.budget=-1", "optimizer.budget"),
    ("workers=0", "workers"),
    ("controller.u_max=0", "controller.u_max"), ("controller.u_max=-5", "controller.u_max"),
    ("bounds.kp0=[600,50]", "bounds.kp0"), ("bounds.ke=[0,inf]", "bounds.ke"),
    ("bounds.ku=[nan,1]", "bounds.ku"),
    ("plant.den=[0,0]", "plant.den"), ("plant.den=[]", "plant.den"), ("plant.num=[1,2,3,4,5]", "plant.num"),
    ("fitness.weights.itae=-1", "fitness.weights.itae"), ("fitness.weights.saturation=-0.1",
                                                          "fitness.weights.saturation"),
    ("+sim.dtt=0.002", "sim.dtt"), ("+optimizer.budgett=100", "optimizer.budgett"), ("+seeed=1", "seeed"),
    ("controller.derivative_kick=maybe", "controller.derivative_kick"), ("figures=maybe", "figures"),
    ("debug=foo", "debug"), ("progress=2", "progress"), ("resume=yes_please", "resume"),
    ("sim.staircase=[[5,2],[0,1]]", "sim.staircase"), ("sim.staircase=[[0,1],[5,2],[5,3]]", "sim.staircase"),
    ("bounds.kp0=[-1e308,1e308]", "bounds.kp0"), ("optimizer.budget=1e20", "optimizer.budget"),
    ("seed=1e30", "seed"),
]
UNKNOWN = [  # a misspelt key with or without +: one line naming it and the nearest known key
    ("sim.dtt=0.002", "sim.dtt: not a key fpid knows (did you mean `sim.dt`?)"),
    ("+sim.dtt=0.002", "sim.dtt: not a key fpid knows (did you mean `sim.dt`?)"),
    ("+optimizer.budgett=100", "optimizer.budgett: not a key fpid knows (did you mean `optimizer.budget`?)"),
    ("+seeed=1", "seeed: not a key fpid knows (did you mean `seed`?)"),
    ("+optimizer.c1=2", "optimizer.c1: not a key of this config (optimizer=pso has it)"),
]


def app(*overrides, **options):
    """Start python -m fpid.run with overrides."""
    return subprocess.Popen([sys.executable, "-m", "fpid.run", *overrides], cwd=ROOT, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, **options)


@pytest.mark.e2e
@pytest.mark.parametrize("override, key", BAD)
def test_bad_value_through_the_cli(tmp_path, override, key):
    directory = tmp_path / "run"
    process = app("+experiment=paper", override, f"hydra.run.dir={directory}")
    _, stderr = process.communicate(timeout=120)
    assert process.returncode == 2
    lines = stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith(f"fpid: error: {key}"), stderr
    assert "Traceback" not in stderr
    assert not directory.exists()


@pytest.mark.parametrize("override, key", BAD)
def test_bad_value_through_the_api(override, key):
    with pytest.raises(ValueError, match=f"^{key.replace('.', '[.]')}"):
        Problem(fpid.compose("paper", [override]))


@pytest.mark.e2e
@pytest.mark.parametrize("override, message", UNKNOWN)
def test_an_unknown_key_is_refused_with_the_nearest_known_one(tmp_path, override, message):
    directory = tmp_path / "run"
    choice = ["optimizer=de"] if "c1" in override else []
    process = app("+experiment=paper", *choice, override, f"hydra.run.dir={directory}")
    _, stderr = process.communicate(timeout=120)
    assert process.returncode == 2 and stderr.strip().splitlines() == [f"fpid: error: {message}; it would be ignored"]
    assert not directory.exists()


@pytest.mark.e2e
@pytest.mark.parametrize("content, message", [
    ("- a\n- b\n", "holds a list, not a mapping"), ("just a string\n", "holds a str, not a mapping"),
    ("", "is empty"), ("sim:\n  dt: [0.001\n", "is not valid YAML at line 3"),
])
def test_an_experiment_file_that_is_not_a_mapping_is_one_line(tmp_path, content, message):
    (tmp_path / "conf" / "experiment").mkdir(parents=True)
    (tmp_path / "conf" / "experiment" / "mine.yaml").write_text(content)
    directory = tmp_path / "run"
    process = app("--config-dir", str(tmp_path / "conf"), "+experiment=mine", f"hydra.run.dir={directory}")
    _, stderr = process.communicate(timeout=120)
    lines = stderr.strip().splitlines()
    assert process.returncode == 2 and len(lines) == 1 and lines[0].startswith("fpid: error: +experiment=mine: ")
    assert message in lines[0] and not directory.exists()


@pytest.mark.e2e
def test_a_run_folder_name_too_long_for_the_file_system_is_one_line_and_leaves_nothing(tmp_path):
    directory = tmp_path / "parent" / ("x" * 300)
    process = app("+experiment=paper", f"hydra.run.dir={directory}")
    _, stderr = process.communicate(timeout=120)
    assert process.returncode == 2 and stderr.strip().splitlines() == [
        f"fpid: error: hydra.run.dir={directory}: cannot create it (a name in it is 300 characters, above this file "
        "system's limit of 255)"]
    assert list(tmp_path.iterdir()) == []


@pytest.mark.e2e
def test_debug_flag_shows_the_traceback(tmp_path):
    process = app("+experiment=paper", "sim.dt=-1", "debug=true", f"hydra.run.dir={tmp_path / 'run'}")
    _, stderr = process.communicate(timeout=120)
    assert process.returncode == 2 and "Traceback" in stderr and "fpid: error: sim.dt" in stderr


@pytest.mark.e2e
def test_resume_without_a_checkpoint_is_a_clear_error_and_keeps_the_dir(tmp_path):
    directory = tmp_path / "run"
    directory.mkdir()
    (directory / "notes.txt").write_text("mine")
    process = app("+experiment=paper", "resume=true", "progress=false", f"hydra.run.dir={directory}")
    _, stderr = process.communicate(timeout=120)
    assert process.returncode == 2 and "checkpoint.json: missing" in stderr
    assert (directory / "notes.txt").read_text() == "mine"


LONG = ["+experiment=paper", "optimizer.budget=6030", "optimizer.swarm_size=30", "progress=false", "seed=5"]


def wait_for(path: Path, timeout: float = 60.0) -> None:
    """Block until path exists."""
    start = time.monotonic()
    while not path.exists():
        assert time.monotonic() - start < timeout, f"{path} never appeared"
        time.sleep(0.02)


@pytest.mark.e2e
@pytest.mark.parametrize("signum", [signal.SIGINT, signal.SIGTERM])
def test_interrupt_then_resume_equals_an_uninterrupted_run(tmp_path, signum):
    directory = tmp_path / "interrupted"
    process = app(*LONG, f"hydra.run.dir={directory}")
    wait_for(directory / store.CHECKPOINT)
    process.send_signal(signum)
    start = time.monotonic()
    _, stderr = process.communicate(timeout=30)
    assert time.monotonic() - start < 10
    assert process.returncode == 130, stderr
    assert "resume=true" in stderr
    assert not (directory / "params.parquet").exists()
    assert not list(directory.rglob("*.tmp"))
    assert json.loads((directory / "run.json").read_text())["status"] == "interrupted"
    saved = store.read_checkpoint(directory).batches
    assert 0 < len(saved) <= 201 and all(len(batch) == 30 for batch in saved)
    if signum != signal.SIGINT:
        return
    resumed = app(*LONG, f"hydra.run.dir={directory}", "resume=true")
    _, stderr = resumed.communicate(timeout=300)
    assert resumed.returncode == 0, stderr[-2000:]
    straight = tmp_path / "straight"
    uninterrupted = app(*LONG, f"hydra.run.dir={straight}", "workers=1")
    _, stderr = uninterrupted.communicate(timeout=300)
    assert uninterrupted.returncode == 0, stderr[-2000:]
    assert pd.read_parquet(directory / "params.parquet").equals(pd.read_parquet(straight / "params.parquet"))
    assert pd.read_parquet(directory / "history.parquet").equals(pd.read_parquet(straight / "history.parquet"))


@pytest.mark.e2e
def test_resume_refuses_other_settings(tmp_path):
    directory = tmp_path / "run"
    process = app("+experiment=paper", "optimizer.budget=12", "optimizer.swarm_size=4", "progress=false",
                  f"hydra.run.dir={directory}")
    assert process.wait(timeout=120) == 0
    process = app("+experiment=paper", "optimizer.budget=12", "optimizer.swarm_size=4", "progress=false", "seed=9",
                  "resume=true", f"hydra.run.dir={directory}")
    _, stderr = process.communicate(timeout=120)
    assert process.returncode == 2 and "other settings" in stderr


@pytest.mark.e2e
def test_a_killed_worker_is_replaced_and_results_are_unchanged(problem):
    X = np.random.default_rng(2).uniform(*problem.bounds.T, (16, 6))
    with WorkerPool(problem, 2) as evaluator:
        victim = evaluator.pids[0]
        os.kill(victim, signal.SIGKILL)
        with pytest.warns(RuntimeWarning, match="died while evaluating chunk 0 of 2; it was replaced"):
            np.testing.assert_array_equal(evaluator(X), problem.raw_metrics(X))
        assert victim not in evaluator.pids and len(evaluator.pids) == 2


@pytest.mark.e2e
def test_a_stopped_worker_is_found_replaced_and_its_chunk_evaluated_again(problem, monkeypatch):
    """A worker stopped with SIGSTOP (or hung) is noticed after its chunk's time limit, not waited for forever."""
    monkeypatch.setattr(pool_module, "HANG_FLOOR", 1.0)
    X = np.random.default_rng(3).uniform(*problem.bounds.T, (16, 6))
    with WorkerPool(problem, 2) as evaluator:
        evaluator(X)  # measures the speed
        victim = evaluator.pids[1]
        os.kill(victim, signal.SIGSTOP)
        started = time.monotonic()
        with pytest.warns(RuntimeWarning, match="did not answer within .* s while evaluating chunk 1 of 2"):
            np.testing.assert_array_equal(evaluator(X), problem.raw_metrics(X))
        assert time.monotonic() - started < 30 and victim not in evaluator.pids
    assert not alive(victim)


class Fragile(Problem):
    """A problem whose workers die on a marked particle (kp0 = -777)."""

    def raw_metrics(self, X, conditions=None):
        X = np.asarray(X, dtype=float).reshape(-1, 6)
        if np.any(X[:, 0] == -777.0) and os.getpid() != self.parent:
            os._exit(1)
        return super().raw_metrics(X, conditions)


@pytest.mark.e2e
def test_a_worker_dying_twice_is_a_clear_error_not_a_hang(paper_cfg):
    fragile = Fragile.__new__(Fragile)
    fragile.parent = os.getpid()
    Problem.__init__(fragile, paper_cfg)
    X = np.tile(fragile.baseline, (6, 1))
    X[3, 0] = -777.0
    evaluator = WorkerPool(fragile, 2)
    with pytest.raises(WorkerError, match=r"chunk \d of 2"), pytest.warns(RuntimeWarning, match="replaced"):
        evaluator(X)
    evaluator.close()


@pytest.fixture(scope="module")
def finished_run(tmp_path_factory):
    directory = tmp_path_factory.mktemp("damage") / "run"
    process = app("+experiment=paper", "optimizer.budget=12", "optimizer.swarm_size=4", "progress=false",
                  f"hydra.run.dir={directory}")
    assert process.wait(timeout=120) == 0
    return directory


@pytest.mark.e2e
@pytest.mark.parametrize("name", ["traces.mcap", "metrics.parquet", "params.parquet", "history.parquet"])
@pytest.mark.parametrize("damage", ["truncate", "remove"])
def test_damaged_run_file_is_named(finished_run, tmp_path, name, damage):
    copy = tmp_path / "copy"
    shutil.copytree(finished_run, copy)
    path = copy / name
    if damage == "remove":
        path.unlink()
    else:
        path.write_bytes(path.read_bytes()[: path.stat().st_size // 2])
    with pytest.raises(store.RunFileError, match=name.replace(".", "[.]")):
        store.read_run(copy)


@pytest.fixture(scope="module")
def quick_problem():
    return Problem(fpid.compose("paper", ["sim.duration=0.3", "sim.step_time=0"]))


finite = st.floats(allow_nan=False, allow_infinity=False, width=64)
wide = st.one_of(finite, st.floats(-1e4, 1e4))


@settings(max_examples=80, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(X=arrays(np.float64, st.tuples(st.integers(1, 9), st.just(6)), elements=wide))
def test_evaluate_never_returns_nan(quick_problem, X):
    frame = quick_problem.evaluate(X)
    values = frame.drop(columns="feasible").to_numpy(dtype=float)
    assert np.all(np.isfinite(values))
    assert frame.feasible.dtype == bool


@pytest.mark.e2e
def test_a_bad_value_in_any_sweep_job_stops_the_sweep_before_it_starts(tmp_path):
    directory = tmp_path / "sweep"
    process = app("-m", "+experiment=paper", "seed=0,1", "bounds.kd0=[5,100],[100,5]", "progress=false",
                  f"hydra.sweep.dir={directory}")
    _, stderr = process.communicate(timeout=120)
    assert process.returncode == 2
    assert "sweep job 1" in stderr and "bounds.kd0" in stderr
    assert not directory.exists()


@pytest.mark.e2e
def test_a_bad_group_choice_in_a_later_sweep_job_stops_the_sweep_before_it_starts(tmp_path):
    directory = tmp_path / "sweep"
    process = app("-m", "+experiment=paper", "seed=0,1", "optimizer=pso,nosuch", "progress=false",
                  f"hydra.sweep.dir={directory}")
    _, stderr = process.communicate(timeout=120)
    assert process.returncode != 0 and "nosuch" in stderr
    assert not directory.exists()  # not even a folder holding only multirun.yaml


@pytest.mark.e2e
def test_interrupt_before_the_first_iteration_says_there_is_nothing_to_resume(tmp_path):
    directory = tmp_path / "early"
    process = app("+experiment=paper", "sim.duration=2000", "progress=false", f"hydra.run.dir={directory}")
    wait_for(directory / ".hydra" / "config.yaml")
    time.sleep(1.0)  # inside the first iteration: 30 particles x 2e6 steps
    process.send_signal(signal.SIGINT)
    _, stderr = process.communicate(timeout=60)
    assert process.returncode == 130, stderr
    assert "nothing to resume" in stderr and "checkpoint" not in stderr and "resume=true" not in stderr
    assert not directory.exists()


@pytest.mark.parametrize("override", ["sim.staircase=[[0,1],[5,2],[10,3]]", "sim.step_time=9"])
def test_a_command_change_too_late_to_settle_is_refused(override):
    with pytest.raises(ValueError, match="leaves .* s of the 10 s simulation to settle"):
        Problem(fpid.compose("paper", [override, "sim.step_time=0"] if "staircase" in override else [override]))


def test_the_console_table_never_prints_nan():
    from fpid.store.report import comparison_table

    metrics = pd.DataFrame({"controller": ["pid", "fuzzy_pid", "pso_fuzzy_pid"], "ITAE": [1.0, 1.0, 0.5],
                            "Ts": [2.0, 2.0, 1.0], "OS": [0.0, 0.0, 0.0], "Eu": [1.0, 1.0, 1.0],
                            "Sr": [0.0, 0.0, 0.0], "feasible": [True, True, True]})
    assert "nan" not in comparison_table(metrics).lower()
    assert "nan" not in comparison_table(metrics, condition="a staircase command").lower()


@pytest.mark.e2e
def test_workers_exit_when_their_parent_is_killed(tmp_path):
    script = ("import fpid, sys, time\n"
              "from fpid.tuning.pool import WorkerPool\n"
              "problem = fpid.Problem(fpid.compose('paper', ['sim.duration=2']))\n"
              "evaluator = WorkerPool(problem, 2)\n"
              "print(' '.join(str(pid) for pid in evaluator.pids), flush=True)\n"
              "time.sleep(120)\n")
    parent = subprocess.Popen([sys.executable, "-c", script], cwd=ROOT, stdout=subprocess.PIPE, text=True)
    workers = [int(pid) for pid in parent.stdout.readline().split()]
    assert len(workers) == 2
    parent.kill()  # SIGKILL: no handler of the parent runs
    parent.wait(timeout=10)
    deadline = time.monotonic() + 10
    while time.monotonic() < deadline and any(alive(pid) for pid in workers):
        time.sleep(0.1)
    assert not any(alive(pid) for pid in workers)


@pytest.mark.e2e
def test_a_problem_too_large_for_memory_is_refused_in_one_line(tmp_path):
    directory = tmp_path / "huge"
    process = app("+experiment=paper", "sim.duration=1e6", f"hydra.run.dir={directory}")
    _, stderr = process.communicate(timeout=60)
    assert process.returncode == 2 and len(stderr.strip().splitlines()) == 1
    assert "sim.duration / sim.dt" in stderr and "GB" in stderr and "memory_limit_gb" in stderr
    assert not directory.exists()
    with pytest.raises(ValueError, match="memory_limit_gb"):
        Problem(fpid.compose("paper", ["sim.duration=20", "memory_limit_gb=0.001"]))


QUICK = ["+experiment=paper", "optimizer.budget=12", "optimizer.swarm_size=4", "progress=false", "figures=false",
         "traces=false", "workers=1"]


@pytest.mark.e2e
def test_a_used_run_folder_is_refused_unless_resume_or_overwrite(tmp_path):
    directory = tmp_path / "run"
    first = app(*QUICK, f"hydra.run.dir={directory}")
    assert first.wait(timeout=120) == 0
    written = (directory / "metrics.parquet").stat().st_mtime_ns
    again = app(*QUICK, f"hydra.run.dir={directory}")
    _, stderr = again.communicate(timeout=120)
    assert again.returncode == 2 and "holds a previous run's results" in stderr and "overwrite=true" in stderr
    assert (directory / "metrics.parquet").stat().st_mtime_ns == written
    replaced = app(*QUICK, f"hydra.run.dir={directory}", "overwrite=true")
    assert replaced.wait(timeout=120) == 0
    assert (directory / "metrics.parquet").stat().st_mtime_ns != written


def test_a_refused_resume_names_the_setting_that_differs(tmp_path):
    tune = fpid.tune

    cfg = fpid.compose("paper", ["optimizer.budget=12", "optimizer.swarm_size=4"])
    tune(cfg, checkpoint=tmp_path)
    other = fpid.compose("paper", ["optimizer.budget=12", "optimizer.swarm_size=4", "fitness.weights.itae=2.0"])
    with pytest.raises(ValueError, match=r"fitness\.weights\.itae \(1\.0 there, 2\.0 now\)"):
        tune(other, checkpoint=tmp_path, resume=True)


@pytest.mark.e2e
def test_misleading_settings_are_warned_about(tmp_path):
    process = app(*QUICK[:-1], "workers=3", "sim.duration=1.5", f"hydra.run.dir={tmp_path / 'run'}")
    _, stderr = process.communicate(timeout=120)
    assert process.returncode == 0
    assert "workers=3 on a machine with" in stderr or (os.cpu_count() or 1) >= 3
    assert "baseline fuzzy PID is not stable within sim.duration = 1.5 s" in stderr


@pytest.mark.e2e
def test_a_resume_says_where_it_continues(tmp_path):
    directory = tmp_path / "interrupted"
    process = app(*LONG, f"hydra.run.dir={directory}")
    wait_for(directory / store.CHECKPOINT)
    process.send_signal(signal.SIGINT)
    process.communicate(timeout=60)
    batches, evaluations = store.checkpoint_size(directory)
    resumed = app(*LONG, f"hydra.run.dir={directory}", "resume=true", "figures=false", "traces=false")
    _, stderr = resumed.communicate(timeout=300)
    assert resumed.returncode == 0, stderr[-2000:]
    assert f"resuming {directory} after batch {batches} ({evaluations} of 6030 evaluations done)" in stderr


def test_a_failing_write_gives_one_clear_error_and_no_half_file(tmp_path, monkeypatch):
    import errno

    def full_disk(self, path, **options):
        Path(path).write_bytes(b"PAR1 half")  # some bytes reach the disk, then it is full
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr(pd.DataFrame, "to_parquet", full_disk)
    with pytest.raises(store.RunWriteError, match=r"metrics\.parquet: cannot write \(No space left on device\)"):
        store.write_table(pd.DataFrame({"a": [1.0]}), tmp_path / "metrics.parquet")
    assert list(tmp_path.iterdir()) == []


@pytest.mark.e2e
def test_a_run_folder_that_cannot_be_created_is_one_line(tmp_path):
    process = app(*QUICK, "hydra.run.dir=/proc/fpid-cannot-exist/run")
    _, stderr = process.communicate(timeout=60)
    assert process.returncode == 2 and "cannot create it" in stderr and len(stderr.strip().splitlines()) == 1


@pytest.mark.e2e
@pytest.mark.parametrize("signum, workers", [(signal.SIGINT, 2), (signal.SIGTERM, 2), (signal.SIGTERM, 1)])
def test_an_interrupt_during_a_long_batch_stops_the_workers_at_once(tmp_path, signum, workers):
    """Within 2 s (SLURM kills 30 s after SIGTERM): the running batch is dropped, what completed is kept.

    With one worker the batch runs in this process, in kernel calls short enough for the signal to be seen.
    """
    directory = tmp_path / "long"
    process = app("+experiment=paper", "optimizer.swarm_size=600", "optimizer.budget=6000", "sim.duration=50",
                  f"workers={workers}", "progress=false", f"hydra.run.dir={directory}")
    wait_for(directory / store.CHECKPOINT, timeout=120)
    time.sleep(0.3)  # inside the second batch: 600 particles x 50,001 steps
    children = descendants(process.pid)
    assert len(children) >= workers  # the workers (if two) and the figure child
    started = time.monotonic()
    process.send_signal(signum)
    _, stderr = process.communicate(timeout=60)
    took = time.monotonic() - started
    assert process.returncode == 130 and "resume=true" in stderr, stderr[-2000:]
    assert took < 3.0, f"{took:.2f} s to stop"  # 2 s is the target; the margin is for a loaded machine
    assert store.checkpoint_size(directory)[1] % 600 == 0
    deadline = time.monotonic() + 5.0
    while time.monotonic() < deadline and any(alive(pid) for pid in children):
        time.sleep(0.1)
    assert not any(alive(pid) for pid in children)
