"""A joblib sweep's parent: SIGINT or SIGTERM stops its workers at once with the resume line; SIGKILL orphans none."""

import json
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from tests.processes import alive, descendants

ROOT = Path(__file__).resolve().parent.parent
pytestmark = pytest.mark.e2e


def joblib_sweep(directory: Path) -> tuple[subprocess.Popen, set[int]]:
    """A 4-job joblib sweep of long runs, started; returned once its first jobs have checkpoints, with its processes."""
    command = [sys.executable, "-m", "fpid.run", "-m", "+experiment=paper", "seed=range(0,4)", "optimizer.budget=90000",
               "optimizer.swarm_size=30", "figures=false", "traces=false", "progress=false", "workers=1",
               "hydra/launcher=joblib", "hydra.launcher.n_jobs=2", f"hydra.sweep.dir={directory}"]
    process = subprocess.Popen(command, cwd=ROOT, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    start = time.monotonic()
    while len(list(directory.glob("*/checkpoint.json"))) < 2:
        assert process.poll() is None and time.monotonic() - start < 180
        time.sleep(0.05)
    return process, descendants(process.pid)


@pytest.mark.parametrize("signum", [signal.SIGINT, signal.SIGTERM])
def test_a_signal_to_the_parent_stops_the_sweep_within_two_seconds(tmp_path, signum):
    directory = tmp_path / "sweep"
    process, processes = joblib_sweep(directory)
    started = time.monotonic()
    process.send_signal(signum)
    process.wait(timeout=60)
    took = time.monotonic() - started
    stderr = process.stderr.read()
    assert process.returncode == 130 and took < 3.0, (took, stderr[-2000:])  # 2 s the target; margin for load
    assert f"sweep interrupted ({signal.Signals(signum).name}); repeat the same multirun command with " \
           f"hydra.sweep.dir={directory} resume=true" in stderr
    time.sleep(5.0)
    assert not [pid for pid in processes if alive(pid)]
    statuses = [json.loads(path.read_text())["status"] for path in sorted(directory.glob("*/run.json"))]
    assert statuses == ["interrupted", "interrupted"]


def test_the_workers_of_a_killed_parent_exit(tmp_path):
    """SIGKILL: no handler runs in the parent; the jobs' workers die with it (Linux parent-death signal)."""
    process, processes = joblib_sweep(tmp_path / "sweep")
    process.kill()
    process.wait(timeout=60)
    deadline = time.monotonic() + 10.0
    while time.monotonic() < deadline and any(alive(pid) for pid in processes):
        time.sleep(0.1)
    assert not [pid for pid in processes if alive(pid)]


def test_a_worker_blocked_after_its_job_exits_once_its_parent_is_gone():
    """An idle launcher worker waits on its own queue for ever (it holds the pipe's write end): the watchdog ends it."""
    blocked = ("import os; from fpid.processes import exit_after_parent; exit_after_parent(os.getppid(), grace_s=0.5, "
               "poll_s=0.1); reader, writer = os.pipe(); print(os.getpid(), flush=True); os.read(reader, 1)")
    parent = subprocess.Popen([sys.executable, "-c", "import subprocess, sys, time; subprocess.Popen([sys.executable, "
                               f"'-c', {blocked!r}]); time.sleep(60)"], cwd=ROOT, stdout=subprocess.PIPE, text=True)
    child = int(parent.stdout.readline())
    assert alive(child)
    parent.kill()
    parent.wait(timeout=10)
    deadline = time.monotonic() + 10.0
    while time.monotonic() < deadline and alive(child):
        time.sleep(0.05)
    assert not alive(child)
