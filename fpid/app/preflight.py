"""Before Hydra runs: refuse bad flags, an experiment file that is not a mapping, a folder in use or holding results."""

import os
import shutil
import tempfile
from pathlib import Path

import yaml

from fpid.app.sweep_resume import hydra_files
from fpid.settings.location import CONFIG_DIR
from fpid.settings.renamed import split_override
from fpid.store.provenance import lock_owner

RESULTS = ("metrics.parquet", "checkpoint.json", "history.parquet")  # what a run leaves that a new one would bury
FLAGS = ("resume", "overwrite")  # read here, before Hydra parses them
FOUND = {}  # folder -> (its .hydra files, its entries) before Hydra wrote there: a refused resume puts them back


def _value(argv: list[str], key: str) -> str | None:
    """The value of key=... among command-line overrides (the last one wins), or None."""
    found = None
    for text in argv:
        name, value = split_override(text)
        if name == key:
            found = value
    return found


def flag(argv: list[str], key: str) -> bool:
    """A true/false override read before Hydra; ValueError naming the key for anything else."""
    value = _value(argv, key)
    if value is None or value.strip().lower() == "false":
        return False
    if value.strip().lower() == "true":
        return True
    raise ValueError(f"{key}: expected true or false, got {value!r}")


def holds_results(folder: Path) -> bool:
    """True when folder, or a job folder in it, holds a run's results."""
    if not folder.is_dir():
        return False
    return any((folder / name).is_file() for name in RESULTS) or any(
        (job / name).is_file() for job in folder.iterdir() if job.is_dir() for name in RESULTS)


def in_use(folder: Path) -> int | None:
    """The pid of a live fpid run holding folder's run.lock, or a job folder's in it; None when none does."""
    if not folder.is_dir():
        return None
    locks = [folder / "run.lock", *(job / "run.lock" for job in folder.iterdir() if job.is_dir())]
    return next((owner for owner in map(lock_owner, locks) if owner is not None), None)


def not_writable(folder: Path) -> str | None:
    """Why folder cannot be created or written in: a name too long, or no write (tried in its nearest parent)."""
    parent = folder
    while not parent.exists() and parent != parent.parent:
        parent = parent.parent
    longest = max((part for part in folder.parts), key=len, default="")
    limit = os.pathconf(parent, "PC_NAME_MAX") if parent.exists() else 255
    if len(longest) > limit:
        return f"a name in it is {len(longest)} characters, above this file system's limit of {limit}"
    try:
        os.rmdir(tempfile.mkdtemp(prefix=".fpid-check-", dir=parent))
    except OSError as error:
        return error.strerror or str(error)
    return None


def check_folder(argv: list[str]) -> str | None:
    """None when the command may go on (removing the folder first with overwrite=true); else one line why not."""
    multirun = "-m" in argv or "--multirun" in argv
    key = "hydra.sweep.dir" if multirun else "hydra.run.dir"
    try:
        resume, overwrite = (flag(argv, name) for name in FLAGS)
    except ValueError as error:
        return str(error)
    given = _value(argv, key)
    if given is None:  # the default folders carry the time: never one in use
        return None
    folder = Path(given)
    problem = not_writable(folder)
    if problem:
        return f"{key}={folder}: cannot create it ({problem})"
    owner = in_use(folder)
    if owner is not None:
        return (f"{key}={folder}: another fpid process (pid {owner}) is running in it; wait for it, or give "
                f"another {key}")
    if resume and not multirun and folder.is_dir():
        FOUND[folder.resolve()] = hydra_files(folder), {entry.name for entry in folder.iterdir()}
    if not holds_results(folder) or resume:
        return None
    if overwrite:
        shutil.rmtree(folder)
        return None
    kind = "sweep" if multirun else "run"
    return (f"{key}={folder}: holds a previous {kind}'s results; add resume=true to continue it, overwrite=true to "
            f"replace it, or give another {key}")


def config_dirs(argv: list[str]) -> list[Path]:
    """Where Hydra looks for config groups: --config-dir / -cd folders first, then the project's conf/."""
    found = []
    for index, text in enumerate(argv):
        for option in ("--config-dir", "-cd"):
            if text == option and index + 1 < len(argv):
                found.append(Path(argv[index + 1]))
            elif text.startswith(option + "="):
                found.append(Path(text.split("=", 1)[1]))
    return [*found, CONFIG_DIR]


def check_experiment(argv: list[str]) -> str | None:
    """None unless +experiment=NAME's file is not valid YAML, is empty, or holds something other than a mapping."""
    names = [name for key, value in map(split_override, argv) if key == "experiment" for name in value.split(",")]
    for name in names:
        path = next((folder / "experiment" / f"{name}.yaml" for folder in config_dirs(argv)
                     if (folder / "experiment" / f"{name}.yaml").is_file()), None)
        if path is None:
            continue  # Hydra names the choices it has
        try:
            content = yaml.safe_load(path.read_text())
        except yaml.YAMLError as error:
            where = getattr(error, "problem_mark", None)
            line = f" at line {where.line + 1}, column {where.column + 1}" if where else ""
            return f"+experiment={name}: {path} is not valid YAML{line} ({getattr(error, 'problem', error)})"
        if content is None:
            return f"+experiment={name}: {path} is empty; an experiment file is a mapping of the keys it changes"
        if not isinstance(content, dict):
            return (f"+experiment={name}: {path} holds a {type(content).__name__}, not a mapping of keys "
                    "(start it with `# @package _global_` and list keys such as `sim: {step: 2}`)")
    return None
