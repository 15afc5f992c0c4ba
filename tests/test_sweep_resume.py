"""A real sweep interrupted part-way and resumed: complete jobs untouched, the aggregate as if never stopped."""

import signal
import subprocess
import sys
import time
from pathlib import Path

import pandas as pd
import pytest

from analysis.aggregate import aggregate

pytestmark = pytest.mark.e2e  # every test here starts the app or a sweep

ROOT = Path(__file__).resolve().parents[1]
SWEEP = ["-m", "+experiment=paper", "seed=range(0,4)", "optimizer.budget=600", "optimizer.swarm_size=6",
         "progress=false", "figures=false", "traces=false", "workers=1"]


def command(directory: Path, *extra) -> list[str]:
    """The sweep's command line into directory."""
    return [sys.executable, "-m", "fpid.run", *SWEEP, f"hydra.sweep.dir={directory}", *extra]


def modification_times(job: Path) -> dict:
    """Every file of a job with its modification time (ns)."""
    return {str(path.relative_to(job)): path.stat().st_mtime_ns for path in job.rglob("*") if path.is_file()}


def test_an_interrupted_sweep_resumes_where_it_stopped(tmp_path):
    stopped = tmp_path / "stopped"
    process = subprocess.Popen(command(stopped), cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 120
    while not (stopped / "2" / "checkpoint.json").is_file() and time.monotonic() < deadline:
        time.sleep(0.02)
    process.send_signal(signal.SIGINT)
    _, stderr = process.communicate(timeout=120)
    assert process.returncode == 130, stderr[-2000:]
    assert "resume=true" in stderr and str(stopped) in stderr
    done = [job for job in ("0", "1") if (stopped / job / "metrics.parquet").is_file()]
    assert done == ["0", "1"]
    before = {job: modification_times(stopped / job) for job in done}
    resumed = subprocess.run(command(stopped, "resume=true"), cwd=ROOT, capture_output=True, text=True, timeout=300)
    assert resumed.returncode == 0, resumed.stderr[-2000:]
    assert resumed.stdout.count("complete, skipped (resume)") >= 2
    assert {job: modification_times(stopped / job) for job in done} == before
    whole = tmp_path / "whole"
    subprocess.run(command(whole), cwd=ROOT, capture_output=True, text=True, timeout=300, check=True)
    pd.testing.assert_frame_equal(aggregate(stopped), aggregate(whole))


def test_a_complete_job_with_other_overrides_is_refused(tmp_path):
    directory = tmp_path / "sweep"
    small = ["-m", "+experiment=paper", "seed=0", "optimizer.budget=12", "optimizer.swarm_size=4", "progress=false",
             "figures=false", "traces=false", "workers=1", f"hydra.sweep.dir={directory}"]
    subprocess.run([sys.executable, "-m", "fpid.run", *small], cwd=ROOT, capture_output=True, check=True, timeout=120)
    changed = [item.replace("seed=0", "seed=5") for item in small] + ["resume=true"]
    result = subprocess.run([sys.executable, "-m", "fpid.run", *changed], cwd=ROOT, capture_output=True, text=True,
                            timeout=120)
    assert result.returncode == 2 and "completed with the overrides" in result.stderr
    assert len(result.stderr.strip().splitlines()) == 1
    assert "are skipped" not in result.stdout  # refused before the sweep says what it skips


def test_display_flags_do_not_block_a_resume_and_the_messages_agree(tmp_path):
    directory = tmp_path / "sweep"
    small = ["-m", "+experiment=paper", "seed=0,1", "optimizer.budget=12", "optimizer.swarm_size=4", "progress=false",
             "figures=false", "traces=false", "workers=1", f"hydra.sweep.dir={directory}"]
    subprocess.run([sys.executable, "-m", "fpid.run", *small], cwd=ROOT, capture_output=True, check=True, timeout=120)
    flags = {"progress=false": "progress=true", "figures=false": "figures=true", "traces=false": "traces=true",
             "workers=1": "workers=2"}
    changed = [flags.get(item, item) for item in small] + ["debug=true", "resume=true"]
    result = subprocess.run([sys.executable, "-m", "fpid.run", *changed], cwd=ROOT, capture_output=True, text=True,
                            timeout=120)
    assert result.returncode == 0, result.stderr[-2000:]
    assert "2 complete jobs are skipped" in result.stdout
    assert result.stdout.count("complete, skipped (resume)") == 2
