"""Before Hydra writes anything: refuse a folder that cannot be made, or holds results (unless resume or overwrite)."""

import os
import shutil
import tempfile
from pathlib import Path

from fpid.settings.renamed import split_override

RESULTS = ("metrics.parquet", "checkpoint.json", "history.parquet")  # what a run leaves that a new one would bury


def _value(argv: list[str], key: str) -> str | None:
    """The value of key=... among command-line overrides (the last one wins), or None."""
    found = None
    for text in argv:
        name, value = split_override(text)
        if name == key:
            found = value
    return found


def _true(value: str | None) -> bool:
    return value is not None and value.strip().lower() in ("true", "1", "yes")


def holds_results(folder: Path) -> bool:
    """True when folder, or a job folder in it, holds a run's results."""
    if not folder.is_dir():
        return False
    return any((folder / name).is_file() for name in RESULTS) or any(
        (job / name).is_file() for job in folder.iterdir() if job.is_dir() for name in RESULTS)


def not_writable(folder: Path) -> str | None:
    """Why folder cannot be created or written in (tried with a scratch folder in its nearest existing parent)."""
    parent = folder
    while not parent.exists() and parent != parent.parent:
        parent = parent.parent
    try:
        os.rmdir(tempfile.mkdtemp(prefix=".fpid-check-", dir=parent))
    except OSError as error:
        return error.strerror or str(error)
    return None


def check_folder(argv: list[str]) -> str | None:
    """None when the command may go on (removing the folder first with overwrite=true); else one line why not."""
    multirun = "-m" in argv or "--multirun" in argv
    key = "hydra.sweep.dir" if multirun else "hydra.run.dir"
    given = _value(argv, key)
    if given is None:  # the default folders carry the time: never one in use
        return None
    folder = Path(given)
    problem = not_writable(folder)
    if problem:
        return f"{key}={folder}: cannot create it ({problem})"
    if not holds_results(folder) or _true(_value(argv, "resume")):
        return None
    if _true(_value(argv, "overwrite")):
        shutil.rmtree(folder)
        return None
    kind = "sweep" if multirun else "run"
    return (f"{key}={folder}: holds a previous {kind}'s results; add resume=true to continue it, overwrite=true to "
            f"replace it, or give another {key}")
