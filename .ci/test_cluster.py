"""The cluster path, real: a single-node SLURM with accounting and a PostgreSQL server, started on this host.

Run by .ci/run after `make test` (as root; it installs Debian packages when missing):
    .venv/bin/python -m pytest .ci/test_cluster.py
- a 4-job seed sweep through hydra/launcher=slurm; one job cancelled mid-run with scancel: the waiting
  parent sees it through sacct and ends by itself with the resume line; resubmitted with resume=true
  it skips the complete jobs, resumes the cancelled one from its checkpoint, and gives the files and the
  aggregate of an uninterrupted sweep;
- Ctrl-C of the waiting parent: exit 130 within 2 s with the resume line, its SLURM jobs cancelled;
- one TPE study shared by two processes through PostgreSQL on localhost.
"""

import json
import os
import signal
import subprocess
import sys
import time
import uuid
from pathlib import Path

import optuna
import pandas as pd
import pytest

ROOT = Path(__file__).resolve().parent.parent
CI = ROOT / ".ci"
PYTHON = sys.executable
SWEEP = ["+experiment=paper", "seed=range(0,4)", "optimizer.budget=45000", "figures=false", "traces=false",
         "progress=false", "workers=1"]
SLURM = ["hydra/launcher=slurm", "hydra.launcher.cpus_per_task=1", "hydra.launcher.poll_s=3"]


def script(name: str, *arguments) -> str:
    """Run one of .ci's set-up scripts; its output."""
    result = subprocess.run(["bash", str(CI / name), *arguments], capture_output=True, text=True, timeout=900)
    assert result.returncode == 0, result.stdout[-3000:] + result.stderr[-3000:]
    return result.stdout


@pytest.fixture(scope="module")
def slurm():
    """munge, MariaDB, slurmdbd, slurmctld and slurmd on this host; stopped afterwards."""
    print(script("slurm-up.sh"))
    yield
    print(script("slurm-down.sh"))


def sweep(directory: Path, *extra, launcher=SLURM) -> subprocess.Popen:
    """The seed sweep's parent, started with SIGINT and SIGTERM at their defaults (as a terminal leaves them)."""
    def defaults():
        signal.signal(signal.SIGINT, signal.SIG_DFL)
        signal.signal(signal.SIGTERM, signal.SIG_DFL)

    command = [PYTHON, "-m", "fpid.run", "-m", *SWEEP, *launcher, f"hydra.sweep.dir={directory}", *extra]
    return subprocess.Popen(command, cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            preexec_fn=defaults)


def wait_for(condition, timeout: float, what: str) -> None:
    """Poll condition() until it holds."""
    deadline = time.monotonic() + timeout
    while not condition():
        assert time.monotonic() < deadline, f"timed out waiting for {what}"
        time.sleep(0.2)


def queue() -> list[str]:
    """The job ids squeue lists (array tasks as ARRAY_TASK)."""
    return subprocess.run(["squeue", "-h", "-o", "%i"], capture_output=True, text=True, check=True).stdout.split()


def slurm_id(directory: Path, job: int) -> str:
    """The SLURM id of sweep job `job` (an array task), from submitit's folder."""
    names = [path.name for path in (directory / ".submitit").iterdir() if "_" not in path.name]
    return f"{sorted(names)[-1]}_{job}"


def status(directory: Path, job: int) -> str | None:
    """run.json's status of one job folder."""
    try:
        return json.loads((directory / str(job) / "run.json").read_text())["status"]
    except (OSError, ValueError, KeyError):
        return None


def test_a_cancelled_job_resumes_and_the_sweep_equals_an_uninterrupted_one(slurm, tmp_path):
    directory = tmp_path / "slurm"
    parent = sweep(directory)
    wait_for(lambda: (directory / "1" / "checkpoint.json").is_file(), 600, "job 1's first checkpoint")
    subprocess.run(["scancel", slurm_id(directory, 1)], check=True)
    _, stderr = parent.communicate(timeout=900)
    assert parent.returncode == 130, stderr[-3000:]
    assert "sweep job 1" in stderr and "CANCELLED" in stderr and f"hydra.sweep.dir={directory} resume=true" in stderr
    assert status(directory, 1) == "interrupted" and (directory / "1" / "checkpoint.json").is_file()
    resumed = sweep(directory, "resume=true")
    out, stderr = resumed.communicate(timeout=900)
    assert resumed.returncode == 0, stderr[-3000:]
    assert "3 complete jobs are skipped" in out + stderr
    assert all(status(directory, job) == "complete" for job in range(4))
    straight = tmp_path / "straight"
    reference = sweep(straight, launcher=[])
    _, stderr = reference.communicate(timeout=1800)
    assert reference.returncode == 0, stderr[-3000:]
    for job in range(4):
        for name in ("params.parquet", "history.parquet", "metrics.parquet"):
            assert (directory / str(job) / name).read_bytes() == (straight / str(job) / name).read_bytes(), (job, name)
    for folder in (directory, straight):
        subprocess.run([PYTHON, "-m", "analysis.aggregate", str(folder)], cwd=ROOT, check=True, capture_output=True)
    pd.testing.assert_frame_equal(pd.read_parquet(directory / "aggregate.parquet"),
                                  pd.read_parquet(straight / "aggregate.parquet"))


def test_ctrl_c_stops_the_waiting_parent_within_two_seconds_and_cancels_its_jobs(slurm, tmp_path):
    directory = tmp_path / "stopped"
    parent = sweep(directory)
    wait_for(lambda: (directory / "0" / "checkpoint.json").is_file(), 600, "job 0's first checkpoint")
    started = time.monotonic()
    parent.send_signal(signal.SIGINT)
    _, stderr = parent.communicate(timeout=60)
    took = time.monotonic() - started
    assert parent.returncode == 130 and took < 2.0, (took, stderr[-3000:])
    assert "sweep interrupted (SIGINT)" in stderr and f"hydra.sweep.dir={directory} resume=true" in stderr
    wait_for(lambda: not queue(), 60, "the sweep's jobs to leave the queue")
    wait_for(lambda: status(directory, 0) == "interrupted", 60, "job 0 to record its interruption")


@pytest.fixture(scope="module")
def postgres() -> str:
    """A PostgreSQL server on 127.0.0.1 and the storage URL of its database; stopped afterwards."""
    output = script("postgres-up.sh", PYTHON)
    yield output.strip().splitlines()[-1].split("storage: ", 1)[1]
    script("postgres-down.sh")


def test_two_processes_share_one_tpe_study_through_postgresql(postgres, tmp_path):
    name = f"fpid-ci-{uuid.uuid4().hex[:8]}"
    command = [PYTHON, "-m", "fpid.run", "+experiment=paper", "optimizer=tpe", "optimizer.budget=60",
               "optimizer.batch_size=10", f"optimizer.storage={postgres}", f"optimizer.study_name={name}",
               "sim.duration=2", "workers=1", "figures=false", "traces=false", "progress=false"]
    jobs = [subprocess.Popen([*command, f"seed={seed}", f"hydra.run.dir={tmp_path / str(seed)}"], cwd=ROOT,
                             stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True, env={**os.environ})
            for seed in (0, 1)]
    for job in jobs:
        _, stderr = job.communicate(timeout=600)
        assert job.returncode == 0, stderr[-3000:]
    study = optuna.load_study(study_name=name, storage=postgres)
    complete = [trial for trial in study.trials if trial.state == optuna.trial.TrialState.COMPLETE]
    assert len(study.trials) == len(complete) == 120
    both = pd.concat([pd.read_parquet(tmp_path / str(seed) / "history.parquet") for seed in (0, 1)])
    assert sorted(both.J) == pytest.approx(sorted(trial.value for trial in complete), rel=0, abs=0)
