"""Checkpoints: every evaluation so far (checkpoint.parquet) and what it holds (checkpoint.json), for resume."""

import json
from pathlib import Path

import pandas as pd

from fpid.store.files import CHECKPOINT, RunFileError, atomic_path
from fpid.store.tables import read_table, write_table

CHECKPOINT_TABLE = "checkpoint.parquet"
OLD_CHECKPOINT = "checkpoint.pkl"


def write_checkpoint(table: pd.DataFrame, batches: int, digest: str, directory: Path,
                     settings: dict | None = None) -> None:
    """The history so far (checkpoint.parquet, `batches` batches) and what it holds (checkpoint.json), atomically."""
    directory = Path(directory)
    write_table(table, directory / CHECKPOINT_TABLE)
    note = {"digest": digest, "batches": batches, "evaluations": len(table), "settings": settings}
    with atomic_path(directory / CHECKPOINT) as temporary:
        Path(temporary).write_text(json.dumps(note))


def flatten(tree, prefix: str = "") -> dict:
    """Nested mappings as {dotted.key: value}."""
    if not isinstance(tree, dict):
        return {prefix: tree}
    flat = {}
    for key, value in tree.items():
        flat.update(flatten(value, f"{prefix}.{key}" if prefix else str(key)))
    return flat


def differences(saved: dict | None, current: dict | None, shown: int = 3) -> str:
    """': key (a there, b now), ...' for the settings that differ, or '' when unknown."""
    if not saved or not current:
        return ""
    old, new = flatten(saved), flatten(current)
    keys = sorted(key for key in old.keys() | new.keys() if old.get(key) != new.get(key))
    listed = ", ".join(f"{key} ({old.get(key)!r} there, {new.get(key)!r} now)" for key in keys[:shown])
    return f": {listed}" + (f" and {len(keys) - shown} more" if len(keys) > shown else "") if keys else ""


def checkpoint_size(directory: Path) -> tuple[int, int] | None:
    """(batches, evaluations) a checkpoint holds, or None without a readable one."""
    try:
        note = json.loads((Path(directory) / CHECKPOINT).read_text())
        return int(note["batches"]), int(note["evaluations"])
    except (OSError, ValueError, KeyError, TypeError):
        return None


def read_checkpoint(directory: Path, digest: str | None = None, settings: dict | None = None) -> list[pd.DataFrame]:
    """The recorded batches of a checkpoint; RunFileError when missing, damaged, old (pickle) or of other settings."""
    directory = Path(directory)
    path = directory / CHECKPOINT
    if not path.is_file():
        if (directory / OLD_CHECKPOINT).is_file():
            raise RunFileError(f"{directory / OLD_CHECKPOINT}: a pickle checkpoint of an older fpid; it is never read "
                               "(a pickle can run code), so start the run again")
        raise RunFileError(f"{path}: missing (nothing to resume)")
    try:
        note = json.loads(path.read_text())
        evaluations = int(note["evaluations"])
    except (ValueError, KeyError, TypeError) as error:
        raise RunFileError(f"{path}: unreadable checkpoint ({error.__class__.__name__})") from None
    if digest is not None and note.get("digest") != digest:
        raise ValueError(f"resume: {path} was written with other settings{differences(note.get('settings'), settings)}"
                         "; repeat the interrupted run's overrides exactly")
    table = read_table(directory / CHECKPOINT_TABLE).iloc[:evaluations]  # the table may be one batch ahead
    if len(table) < evaluations:
        raise RunFileError(f"{directory / CHECKPOINT_TABLE}: holds {len(table)} of {evaluations} evaluations")
    return [frame for _, frame in table.groupby("iteration", sort=True)]
