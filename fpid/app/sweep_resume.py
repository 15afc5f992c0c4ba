"""Resumable runs and sweeps: complete jobs skipped, their files untouched; a refused resume undone; the rest go on."""

import json
import os
import shutil
import sys
from pathlib import Path

from fpid.settings.renamed import split_override
from fpid.store.files import atomic_path

SNAPSHOT = ".resume_snapshot.json"  # in the sweep dir: each job's .hydra files as the resumed sweep found them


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


def hydra_files(folder: Path) -> dict:
    """A run folder's .hydra files as they are: text and modification time of each."""
    return {str(path.relative_to(folder)): {"text": path.read_text(), "mtime_ns": path.stat().st_mtime_ns}
            for path in sorted((Path(folder) / ".hydra").glob("*.yaml"))}


def put_back(folder: Path, files: dict, before: set | None = None) -> None:
    """Write saved .hydra files back with their modification times (Hydra rewrites them before any of our code).

    before: the folder's entries when the files were saved; Hydra's .hydra/ and run.log are removed if new.
    """
    for name, saved in files.items():
        path = Path(folder) / name
        path.write_text(saved["text"])
        os.utime(path, ns=(saved["mtime_ns"], saved["mtime_ns"]))
    if before is not None:
        if ".hydra" not in before:
            shutil.rmtree(Path(folder) / ".hydra", ignore_errors=True)
        if "run.log" not in before:
            (Path(folder) / "run.log").unlink(missing_ok=True)


def take_snapshot(sweep_dir: Path) -> int:
    """Record the .hydra files of every job; how many jobs are complete (skipped by the resumed sweep)."""
    sweep_dir = Path(sweep_dir)
    if not sweep_dir.is_dir():
        print(f"fpid: resume=true but {sweep_dir} does not exist: every job starts fresh (give the interrupted "
              "sweep's hydra.sweep.dir)", file=sys.stderr)
        return 0
    jobs = {}
    for job in sorted(path for path in sweep_dir.iterdir() if (path / ".hydra").is_dir()):
        status, overrides = job_status(job)
        complete = status == "complete" and (job / "metrics.parquet").is_file()
        jobs[job.name] = {"overrides": without_resume(overrides), "files": hydra_files(job), "complete": complete}
    with atomic_path(sweep_dir / SNAPSHOT) as temporary:
        Path(temporary).write_text(json.dumps(jobs))
    return sum(entry["complete"] for entry in jobs.values())


def snapshot_of(job: Path, sweep_dir: Path) -> dict | None:
    """A job's .hydra files as the resumed sweep found them (None when the snapshot does not hold it)."""
    try:
        jobs = json.loads((Path(sweep_dir) / SNAPSHOT).read_text())
    except (OSError, ValueError):
        return None
    entry = jobs.get(Path(job).name)
    return None if entry is None else entry["files"]


def skip_if_complete(job: Path, sweep_dir: Path, overrides: list[str]) -> bool:
    """True for a job the snapshot holds as complete: its .hydra files are put back as they were.

    ValueError when the complete job ran with other overrides than this sweep gives it.
    """
    try:
        jobs = json.loads((Path(sweep_dir) / SNAPSHOT).read_text())
    except (OSError, ValueError):
        return False
    entry = jobs.get(Path(job).name)
    if entry is None or not entry.get("complete", True):
        return False
    if entry["overrides"] != without_resume(overrides):
        raise ValueError(f"resume: {job} completed with the overrides {' '.join(entry['overrides'])}, this sweep "
                         f"gives it {' '.join(without_resume(overrides))}; resume with the interrupted sweep's "
                         "exact command, or give another hydra.sweep.dir")
    put_back(job, entry["files"])
    return True
