"""Resumable sweeps: completed jobs are skipped with their files untouched, the rest resume or start."""

import json
import os
import sys
from pathlib import Path

from fpid.settings.renamed import split_override
from fpid.store.files import atomic_path

SNAPSHOT = ".resume_snapshot.json"  # in the sweep dir: each complete job's .hydra files as they were


def without_resume(overrides) -> list[str]:
    """Overrides with any resume=... left out (the one override a resumed sweep adds)."""
    return [text for text in overrides if split_override(text)[0] != "resume"]


def job_status(job: Path) -> tuple[str | None, list[str]]:
    """A job folder's run.json status and overrides (None and [] when it has none)."""
    try:
        record = json.loads((job / "run.json").read_text())
    except (OSError, ValueError):
        return None, []
    return record.get("status"), list(record.get("overrides") or [])


def take_snapshot(sweep_dir: Path) -> int:
    """Record the .hydra files (text and modification time) of every complete job; how many were recorded."""
    sweep_dir = Path(sweep_dir)
    if not sweep_dir.is_dir():
        print(f"fpid: resume=true but {sweep_dir} does not exist: every job starts fresh (give the interrupted "
              "sweep's hydra.sweep.dir)", file=sys.stderr)
        return 0
    jobs = {}
    for job in sorted(path for path in sweep_dir.iterdir() if path.is_dir()):
        status, overrides = job_status(job)
        if status != "complete" or not (job / "metrics.parquet").is_file():
            continue
        files = {str(path.relative_to(job)): {"text": path.read_text(), "mtime_ns": path.stat().st_mtime_ns}
                 for path in sorted((job / ".hydra").glob("*.yaml"))}
        jobs[job.name] = {"overrides": without_resume(overrides), "files": files}
    with atomic_path(sweep_dir / SNAPSHOT) as temporary:
        Path(temporary).write_text(json.dumps(jobs))
    return len(jobs)


def skip_if_complete(job: Path, sweep_dir: Path, overrides: list[str]) -> bool:
    """True for a job the snapshot holds as complete: its .hydra files are put back as they were.

    ValueError when the complete job ran with other overrides than this sweep gives it.
    """
    try:
        jobs = json.loads((Path(sweep_dir) / SNAPSHOT).read_text())
    except (OSError, ValueError):
        return False
    entry = jobs.get(Path(job).name)
    if entry is None:
        return False
    if entry["overrides"] != without_resume(overrides):
        raise ValueError(f"resume: {job} completed with the overrides {' '.join(entry['overrides'])}, this sweep "
                         f"gives it {' '.join(without_resume(overrides))}; resume with the interrupted sweep's "
                         "exact command, or give another hydra.sweep.dir")
    for name, saved in entry["files"].items():
        path = Path(job) / name
        path.write_text(saved["text"])
        os.utime(path, ns=(saved["mtime_ns"], saved["mtime_ns"]))
    return True
