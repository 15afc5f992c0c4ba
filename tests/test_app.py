"""End to end through the Hydra app: every run file written and read back."""

import json
import subprocess
import sys
from pathlib import Path

import pandas as pd
import pytest
from mcap.reader import make_reader

from fpid import store

pytestmark = pytest.mark.e2e  # every test here starts the app or a sweep

ROOT = Path(__file__).resolve().parents[1]
SMALL = ["optimizer.budget=24", "optimizer.swarm_size=6", "progress=false"]


def run_app(*overrides, check=True):
    """python -m fpid.run with overrides; the finished process."""
    result = subprocess.run([sys.executable, "-m", "fpid.run", *overrides], cwd=ROOT, capture_output=True,
                            text=True, timeout=300)
    if check:
        assert result.returncode == 0, result.stderr[-3000:]
    return result


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory):
    directory = tmp_path_factory.mktemp("app") / "run"
    result = run_app("+experiment=paper", *SMALL, f"hydra.run.dir={directory}")
    assert "paper table" in result.stdout and "change paper" in result.stdout and "tuned parameters" in result.stdout
    return directory


def test_every_file_is_written(run_dir):
    for name in ("metrics.parquet", "params.parquet", "history.parquet", "traces.mcap", ".hydra/config.yaml"):
        assert (run_dir / name).is_file(), name
    for name in ("step_response", "control_input", "convergence", "membership", "surfaces"):
        assert (run_dir / "figures" / f"{name}.png").stat().st_size > 1000
    assert not list(run_dir.rglob("*.tmp"))
    log = (run_dir / "run.log").read_text()  # the console's record
    assert "paper table" in log and "tuned parameters" in log and f"run written to {run_dir}" in log


def test_run_reads_back(run_dir):
    run = store.read_run(run_dir)
    assert run.metrics.controller.tolist() == ["pid", "fuzzy_pid", "pso_fuzzy_pid"]
    assert {"ITAE", "Ts", "OS", "Eu", "Sr", "J", "feasible"} <= set(run.metrics.columns)
    assert run.params.columns.tolist() == ["controller", "kp0", "ki0", "kd0", "ke", "kec", "ku"]
    assert run.params.ku.iloc[0] == 0.0
    assert len(run.history) == 4 * 6
    assert {"iteration", "particle", "kp0", "J", "feasible", "ITAE"} <= set(run.history.columns)
    assert set(run.traces) == {"pid", "fuzzy_pid", "pso_fuzzy_pid"}
    assert len(run.traces["pid"]) == 10001


def test_mcap_is_foxglove_ready(run_dir):
    with open(run_dir / "traces.mcap", "rb") as stream:
        reader = make_reader(stream)
        summary = reader.get_summary()
        topics = {channel.topic for channel in summary.channels.values()}
        assert topics == {"/pid/state", "/fuzzy_pid/state", "/pso_fuzzy_pid/state"}
        schema = next(iter(summary.schemas.values()))
        assert schema.encoding == "jsonschema"
        assert set(json.loads(schema.data)["properties"]) == {"t", "r", "z", "e", "ec", "u", "kp", "ki", "kd"}
        count = 0
        for _, _, message in reader.iter_messages(topics=["/fuzzy_pid/state"]):
            payload = json.loads(message.data, parse_constant=refuse_constant)
            assert message.log_time == round(payload["t"] * 1e9)
            count += 1
        assert count == 10001


def refuse_constant(name):
    """json.loads hook: NaN and Infinity are not JSON."""
    raise AssertionError(f"{name} in a JSON message")


def test_same_seed_gives_equal_params_for_any_worker_count(run_dir, tmp_path):
    other = tmp_path / "again"
    run_app("+experiment=paper", *SMALL, "workers=1", f"hydra.run.dir={other}")
    assert pd.read_parquet(other / "params.parquet").equals(pd.read_parquet(run_dir / "params.parquet"))


def test_a_sweep_run_can_skip_figures_and_traces(tmp_path):
    directory = tmp_path / "lean"
    run_app("+experiment=paper", *SMALL, "figures=false", "traces=false", f"hydra.run.dir={directory}")
    assert (directory / "metrics.parquet").is_file() and (directory / "history.parquet").is_file()
    assert not (directory / "traces.mcap").exists() and not (directory / "figures").exists()


def test_run_json_says_which_code_made_the_run(run_dir):
    record = json.loads((run_dir / "run.json").read_text())
    assert record["status"] == "complete" and record["wall_s"] > 0
    assert record["start"] <= record["end"]
    assert "git_commit" in record or "package_version" in record
    assert record["packages"]["numpy"] and record["python"].startswith("3.")
    assert "+experiment=paper" in record["overrides"] and record["host"]


def test_a_second_process_in_one_run_folder_is_refused_and_a_dead_ones_lock_taken_over(tmp_path):
    import os

    from fpid.store.provenance import process_start

    directory = tmp_path / "locked"
    directory.mkdir()
    (directory / "run.lock").write_text(f"{os.getpid()} {process_start(os.getpid())}")  # a live owner: this test
    refused = run_app("+experiment=paper", *SMALL, f"hydra.run.dir={directory}", check=False)
    assert refused.returncode == 2 and "another fpid process" in refused.stderr
    gone = subprocess.run([sys.executable, "-c", "import os; print(os.getpid())"], capture_output=True, text=True)
    (directory / "run.lock").write_text(gone.stdout.strip())  # that process has exited
    taken = run_app("+experiment=paper", *SMALL, f"hydra.run.dir={directory}")
    assert "taking over" in taken.stderr and (directory / "metrics.parquet").is_file()
    assert not (directory / "run.lock").exists()


def test_the_run_catalogue(run_dir, tmp_path):
    import shutil

    root = tmp_path / "root"
    shutil.copytree(run_dir, root / "paper" / "a")
    broken = root / "paper" / "b"
    shutil.copytree(run_dir / ".hydra", broken / ".hydra")
    (broken / "checkpoint.json").write_text("{}")
    result = subprocess.run([sys.executable, "-m", "analysis.runs", str(root), "--where", "status == 'complete'"],
                            cwd=ROOT, capture_output=True, text=True, timeout=120)
    assert result.returncode == 0, result.stderr
    assert "1 of 2 runs" in result.stdout
    table = pd.read_parquet(root / "catalog.parquet").set_index("path")
    assert table.loc["paper/a", "status"] == "complete" and table.loc["paper/b", "status"] == "interrupted"
    assert table.loc["paper/a", "experiment"] == "paper" and table.loc["paper/a", "optimizer"] == "pso"
    metrics = pd.read_parquet(run_dir / "metrics.parquet").set_index("controller")
    assert table.loc["paper/a", "pso_fuzzy_pid.ITAE"] == metrics.loc["pso_fuzzy_pid", "ITAE"]
    assert table.loc["paper/a", "wall_s"] > 0 and table.loc["paper/a", "git_commit"]
    bad = subprocess.run([sys.executable, "-m", "analysis.runs", str(root), "--where", "nonsense ==="], cwd=ROOT,
                         capture_output=True, text=True, timeout=120)
    assert bad.returncode == 2 and bad.stderr.startswith("analysis.runs: error: --where")


@pytest.mark.parametrize("command, expected", [
    (["fpid.run", "--help"], ["Examples", "optimizer: cmaes, de, de_cma, ga, nsga2, pso, random, tpe", "bounds.{kp0"]),
    (["analysis.aggregate", "--help"], ["usage: python -m analysis.aggregate"]),
    (["analysis.runs", "--help"], ["usage: python -m analysis.runs", "--where"]),
])
def test_help_pages_name_the_real_commands(command, expected):
    result = subprocess.run([sys.executable, "-m", *command], cwd=ROOT, capture_output=True, text=True, timeout=60)
    assert result.returncode == 0
    for text in expected:
        assert text in result.stdout, text
