"""Resume, round three: a refusal leaves the folder as it was, corrupt checkpoints are refused, nothing is lost."""

import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

import fpid
from fpid import store
from fpid.store.checkpoint import CHECKPOINT_TABLE
from tests.interrupting import Stop, stop_after

ROOT = Path(__file__).resolve().parent.parent
RUN = ["+experiment=paper", "optimizer.budget=1200", "optimizer.swarm_size=6", "sim.duration=3", "progress=false",
       "figures=false", "seed=2"]


def app(*overrides) -> subprocess.Popen:
    """python -m fpid.run with overrides, started."""
    return subprocess.Popen([sys.executable, "-m", "fpid.run", *overrides], cwd=ROOT, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)


def folder_state(directory: Path) -> dict:
    """Every file below directory: its bytes and modification time."""
    return {str(path.relative_to(directory)): (path.read_bytes(), path.stat().st_mtime_ns)
            for path in sorted(directory.rglob("*")) if path.is_file()}


@pytest.fixture(scope="module")
def interrupted(tmp_path_factory) -> Path:
    """A run stopped with SIGINT after a few checkpointed batches."""
    directory = tmp_path_factory.mktemp("resume") / "run"
    process = app(*RUN, f"hydra.run.dir={directory}")
    start = time.monotonic()
    while (store.checkpoint_size(directory) or (0, 0))[0] < 3:
        assert time.monotonic() - start < 120 and process.poll() is None
        time.sleep(0.02)
    process.send_signal(signal.SIGINT)
    assert process.wait(timeout=60) == 130
    return directory


@pytest.mark.e2e
@pytest.mark.parametrize("change, named", [
    ("optimizer.c1=2.0", "optimizer.c1 (1.5 there, 2.0 now)"),
    ("controller.kp0=310", "controller.kp0 (300.0 there, 310.0 now)"),
    ("sim.disturbance.amplitude=2", "sim.disturbance.amplitude (0.0 there, 2.0 now)"),
])
def test_a_refused_resume_leaves_the_folder_byte_for_byte_and_names_the_key_as_typed(interrupted, change, named):
    before = folder_state(interrupted)
    process = app(*RUN, change, "resume=true", f"hydra.run.dir={interrupted}")
    _, stderr = process.communicate(timeout=120)
    assert process.returncode == 2 and named in stderr, stderr[-2000:]
    assert "resuming" not in stderr  # it checks before it announces
    assert folder_state(interrupted) == before


@pytest.mark.e2e
def test_a_resume_of_a_folder_without_a_checkpoint_leaves_no_trace(tmp_path):
    directory = tmp_path / "run"
    directory.mkdir()
    (directory / "notes.txt").write_text("mine")
    process = app(*RUN, "resume=true", f"hydra.run.dir={directory}")
    _, stderr = process.communicate(timeout=120)
    assert process.returncode == 2 and "checkpoint.json: missing" in stderr
    assert folder_state(directory) == {"notes.txt": (b"mine", (directory / "notes.txt").stat().st_mtime_ns)}


def small(optimizer: str = "pso") -> object:
    """A short tuning problem's config: 5 batches of 8 in a 2 s simulation."""
    size = {"pso": "optimizer.swarm_size=8", "random": "optimizer.batch_size=8"}[optimizer]
    return fpid.compose("paper", [f"optimizer={optimizer}", "optimizer.budget=40", size, "sim.duration=2",
                                  "workers=1"])


@pytest.mark.parametrize("optimizer", ["pso", "random"])
def test_a_checkpoint_with_one_changed_value_is_refused_as_corrupt(tmp_path, optimizer):
    """Random search's asks do not depend on the results, so only the checksum can catch it."""
    cfg = small(optimizer)
    with pytest.raises(Stop):
        fpid.tune(cfg, checkpoint=tmp_path, on_batch=stop_after(24))
    table = pd.read_parquet(tmp_path / CHECKPOINT_TABLE)
    flipped = table.Ts.to_numpy().copy()
    flipped[5] = np.frombuffer((flipped[5:6].view(np.int64) ^ 1).tobytes())[0]  # its lowest bit
    table["Ts"] = flipped
    table.to_parquet(tmp_path / CHECKPOINT_TABLE, index=False)
    with pytest.raises(store.RunFileError, match="checkpoint.parquet: corrupt"):
        fpid.tune(cfg, checkpoint=tmp_path, resume=True)


def test_a_checkpoint_with_garbled_bytes_is_refused(tmp_path):
    cfg = small()
    with pytest.raises(Stop):
        fpid.tune(cfg, checkpoint=tmp_path, on_batch=stop_after(24))
    path = tmp_path / CHECKPOINT_TABLE
    original = path.read_bytes()
    for offset in range(200, len(original) - 200, max(1, (len(original) - 400) // 12)):
        garbled = bytearray(original)
        garbled[offset:offset + 59] = bytes(59)
        path.write_bytes(bytes(garbled))
        with pytest.raises(store.RunFileError, match="checkpoint.parquet: corrupt"):
            fpid.tune(cfg, checkpoint=tmp_path, resume=True)


@pytest.mark.parametrize("stopped_at", [16, 40])
def test_timing_keeps_every_batch_across_a_resume(tmp_path, stopped_at):
    """Stopped part-way, or after the last batch (a crash before the results were written)."""
    cfg = small()
    if stopped_at < 40:
        with pytest.raises(Stop):
            fpid.tune(cfg, checkpoint=tmp_path, on_batch=stop_after(stopped_at))
    else:
        fpid.tune(cfg, checkpoint=tmp_path)
    resumed = fpid.tune(cfg, checkpoint=tmp_path, resume=True)
    assert resumed.timing.iteration.tolist() == list(range(5))
    assert resumed.timing.evaluations.sum() == 40 and (resumed.timing.evaluate_s > 0).all()


@pytest.mark.e2e
def test_a_resume_removes_the_temporaries_a_killed_run_left(interrupted):
    leftovers = [interrupted / ".traces.mcap.k1x2.tmp", interrupted / "figures" / ".convergence.png.z9.tmp"]
    for path in leftovers:
        path.parent.mkdir(exist_ok=True)
        path.write_bytes(b"half")
    process = app(*RUN, "resume=true", "optimizer.budget=1200", f"hydra.run.dir={interrupted}")
    _, stderr = process.communicate(timeout=300)
    assert process.returncode == 0, stderr[-2000:]
    assert not any(path.exists() for path in leftovers) and not list(interrupted.rglob("*.tmp"))
    timing = pd.read_parquet(interrupted / "timing.parquet")
    assert timing.iteration.tolist() == list(range(200))


def test_a_crash_between_the_two_checkpoint_files_resumes_from_the_last_table(tmp_path):
    """The note is written first; beside the last table it still describes it (one batch behind)."""
    cfg = small()
    with pytest.raises(Stop):
        fpid.tune(cfg, checkpoint=tmp_path, on_batch=stop_after(16))
    last_table = (tmp_path / CHECKPOINT_TABLE).read_bytes()
    saved = store.read_checkpoint(tmp_path)
    longer = pd.concat([*saved.batches, saved.batches[-1].assign(iteration=len(saved.batches))])
    store.write_checkpoint(longer, tmp_path, {**saved.note, "batches": len(saved.batches) + 1})
    (tmp_path / CHECKPOINT_TABLE).write_bytes(last_table)  # the crash: the new table never renamed into place
    behind = store.read_checkpoint(tmp_path)
    assert len(behind.batches) == len(saved.batches) and behind.note["evaluations"] == 16
    resumed = fpid.tune(cfg, checkpoint=tmp_path, resume=True)
    pd.testing.assert_frame_equal(resumed.history, fpid.tune(cfg).history)


@pytest.mark.e2e
@pytest.mark.parametrize("second", [["overwrite=true"], ["resume=true"], []])
def test_a_folder_another_run_is_writing_is_refused_even_with_overwrite(tmp_path, second):
    directory = tmp_path / "run"
    first = app(*RUN, "optimizer.budget=600000", f"hydra.run.dir={directory}")
    while store.checkpoint_size(directory) is None:
        assert first.poll() is None
        time.sleep(0.02)
    hydra_config = (directory / ".hydra" / "config.yaml").read_bytes()
    refused = app(*RUN, "seed=7", *second, f"hydra.run.dir={directory}")
    _, stderr = refused.communicate(timeout=120)
    assert refused.returncode == 2 and f"another fpid process (pid {first.pid}) is running in it" in stderr
    assert (directory / ".hydra" / "config.yaml").read_bytes() == hydra_config
    assert first.poll() is None  # still running, undisturbed
    first.send_signal(signal.SIGINT)
    assert first.wait(timeout=60) == 130
    assert "seed=7" not in (directory / "run.log").read_text() + (directory / ".hydra" / "overrides.yaml").read_text()


@pytest.mark.e2e
@pytest.mark.parametrize("lock", ["{pid}", "{pid} 12345"])
def test_a_stale_lock_whose_pid_now_belongs_to_another_process_is_taken_over(tmp_path, lock):
    """A pid-only lock of an older fpid (the pid's command is not fpid), or a start time that is not the pid's."""
    stranger = subprocess.Popen(["sleep", "60"])
    try:
        directory = tmp_path / "run"
        directory.mkdir()
        (directory / "run.lock").write_text(lock.format(pid=stranger.pid))
        process = app(*RUN, "optimizer.budget=12", f"hydra.run.dir={directory}")
        _, stderr = process.communicate(timeout=120)
        assert process.returncode == 0, stderr[-2000:]
        assert "taking over" in stderr and not (directory / "run.lock").exists()
    finally:
        stranger.kill()
