"""Resumable runs and sweeps: complete jobs skipped, their files untouched; a refused resume undone; the rest go on."""

import json
import os
import shutil
import sys
from pathlib import Path

from fpid.settings.renamed import split_override
from fpid.store.files import atomic_path

SNAPSHOT = ".resume_snapshot.json"  # in the sweep dir: each job's .hydra files as the resumed sweep found them


NEUTRAL = ("resume", "progress", "figures", "traces", "workers", "debug")  # change how a job runs, not its result


def without_resume(overrides) -> list[str]:
    """Overrides with any resume=... left out (a requeued job adds resume=true itself)."""
    return [text for text in overrides if split_override(text)[0] != "resume"]


def result_overrides(overrides) -> list[str]:
    """Overrides that shape a job's result: resume and the display and process flags (NEUTRAL) left out."""
    return [text for text in overrides if split_override(text)[0].lstrip("+~") not in NEUTRAL]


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
        jobs[job.name] = {"overrides": result_overrides(overrides), "files": hydra_files(job), "complete": complete}
    with atomic_path(sweep_dir / SNAPSHOT) as temporary:
        Path(temporary).write_text(json.dumps(jobs))
    return sum(entry["complete"] for entry in jobs.values())


def snapshot_of(job: Path, sweep_dir: Path) -> dict | None:
    """A job's .hydra files as the resumed sweep found them (None when the snapshot does not hold it)."""
    entry = read_snapshot(sweep_dir).get(Path(job).name)
    return None if entry is None else entry["files"]


def refusal(job: Path, completed: list[str], given) -> str | None:
    """Why a complete job cannot be skipped under the overrides this sweep gives it (None: it can)."""
    if completed == result_overrides(given):
        return None
    return (f"resume: {job} completed with the overrides {' '.join(completed)}, this sweep gives it "
            f"{' '.join(result_overrides(given))} ({', '.join(NEUTRAL)} may differ); resume with the interrupted "
            "sweep's command, or give another hydra.sweep.dir")


def check_planned(sweep_dir: Path, planned: list[list[str]]) -> None:
    """ValueError naming the first complete job whose result overrides differ from its planned ones (by job number)."""
    for name, entry in read_snapshot(sweep_dir).items():
        if entry.get("complete", True) and name.isdigit() and int(name) < len(planned):
            reason = refusal(Path(sweep_dir) / name, entry["overrides"], planned[int(name)])
            if reason:
                raise ValueError(reason)


def read_snapshot(sweep_dir: Path) -> dict:
    """The snapshot's jobs by folder name ({} without one)."""
    try:
        return json.loads((Path(sweep_dir) / SNAPSHOT).read_text())
    except (OSError, ValueError):
        return {}


def skip_if_complete(job: Path, sweep_dir: Path, overrides: list[str]) -> bool:
    """True for a job the snapshot holds as complete: its .hydra files are put back as they were.

    ValueError when the complete job ran with other result-shaping overrides than this sweep gives it.
    """
    entry = read_snapshot(sweep_dir).get(Path(job).name)
    if entry is None or not entry.get("complete", True):
        return False
    reason = refusal(Path(job), entry["overrides"], overrides)
    if reason:
        raise ValueError(reason)
    put_back(job, entry["files"])
    return True
