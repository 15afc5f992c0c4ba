"""Checkpoints: every evaluation so far (checkpoint.parquet) and what it holds (checkpoint.json), for resume.

checkpoint.json carries the settings' digest and record, the count of batches and evaluations, the timing of
every batch, and the SHA-256 of the table's bytes: a resume refuses a table that matches neither it nor the one
written before it.
"""

import hashlib
import json
from dataclasses import dataclass
from pathlib import Path

import pandas as pd

from fpid.store.files import CHECKPOINT, RunFileError, atomic_path
from fpid.store.tables import read_table

CHECKPOINT_TABLE = "checkpoint.parquet"
OLD_CHECKPOINT = "checkpoint.pkl"


@dataclass
class Checkpoint:
    """A checkpoint read back: its note (checkpoint.json) and its recorded batches, one DataFrame each."""

    note: dict
    batches: list[pd.DataFrame]

    @property
    def timing(self) -> list[dict]:
        """The recorded batches' timing rows (iteration, evaluations, evaluate_s, ask_tell_s)."""
        return list(self.note.get("timing") or [])


def file_digest(path: Path) -> str:
    """SHA-256 of a file's bytes, hex."""
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


def write_checkpoint(table: pd.DataFrame, directory: Path, note: dict) -> None:
    """checkpoint.json (note, size, the new table's SHA-256 and the last one's), then checkpoint.parquet.

    Each is written atomically. A crash between the two leaves the new note beside the last table, which its
    `previous` entry still describes, so a resume goes on from the last table.
    """
    directory = Path(directory)
    try:
        last = read_note(directory)
        previous = {key: last[key] for key in ("sha256", "evaluations", "batches")}
    except (RunFileError, KeyError):
        previous = None
    with atomic_path(directory / CHECKPOINT_TABLE) as table_file:
        table.to_parquet(table_file, index=False)
        note = {**note, "evaluations": len(table), "sha256": file_digest(table_file), "previous": previous}
        with atomic_path(directory / CHECKPOINT) as temporary:
            Path(temporary).write_text(json.dumps(note))


def checkpoint_size(directory: Path) -> tuple[int, int] | None:
    """(batches, evaluations) a checkpoint holds, or None without a readable one."""
    try:
        note = json.loads((Path(directory) / CHECKPOINT).read_text())
        return int(note["batches"]), int(note["evaluations"])
    except (OSError, ValueError, KeyError, TypeError):
        return None


def read_note(directory: Path) -> dict:
    """checkpoint.json; RunFileError when missing, unreadable, or an old pickle checkpoint is there instead."""
    directory = Path(directory)
    path = directory / CHECKPOINT
    if not path.is_file():
        if (directory / OLD_CHECKPOINT).is_file():
            raise RunFileError(f"{directory / OLD_CHECKPOINT}: a pickle checkpoint of an older fpid; it is never read "
                               "(a pickle can run code), so start the run again")
        raise RunFileError(f"{path}: missing (nothing to resume)")
    try:
        note = json.loads(path.read_text())
        int(note["evaluations"]), int(note["batches"])
    except (ValueError, KeyError, TypeError) as error:
        raise RunFileError(f"{path}: unreadable checkpoint ({error.__class__.__name__}); start the run again") from None
    return note


def read_checkpoint(directory: Path) -> Checkpoint:
    """The note and the recorded batches; RunFileError when missing, damaged or corrupt (SHA-256)."""
    directory = Path(directory)
    note = read_note(directory)
    path = directory / CHECKPOINT_TABLE
    if "sha256" not in note:
        raise RunFileError(f"{directory / CHECKPOINT}: has no checksum (written by an older fpid); start the run again")
    if not path.is_file():
        raise RunFileError(f"{path}: missing")
    digest = file_digest(path)
    if digest != note["sha256"]:
        previous = note.get("previous") or {}
        if digest != previous.get("sha256"):
            raise RunFileError(f"{path}: corrupt (its SHA-256 is not the one {CHECKPOINT} records); it is not "
                               "replayed: start the run again")
        note = {**note, **previous, "timing": note.get("timing", [])[:previous["batches"]]}  # one batch behind
    table = read_table(path)
    if len(table) != int(note["evaluations"]):
        raise RunFileError(f"{path}: holds {len(table)} of {note['evaluations']} evaluations")
    return Checkpoint(note, [frame for _, frame in table.groupby("iteration", sort=True)])
