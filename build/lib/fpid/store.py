"""Run files: atomic Parquet, MCAP traces (JSON + jsonschema), checkpoints, and readers."""

import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd
from mcap.reader import make_reader
from mcap.writer import Writer

from fpid.files import CHECKPOINT, RunFileError, RunWriteError, atomic_path  # noqa: F401 (store.CHECKPOINT, ...)
from fpid.kernel import TRACE_FIELDS

TABLES = ("metrics", "params", "history")
CHECKPOINT_TABLE = "checkpoint.parquet"
OLD_CHECKPOINT = "checkpoint.pkl"
STATE_SCHEMA = {
    "title": "fpid.ControllerState",
    "description": "One control step: t (s), r, z, e (m), ec (m/s), u (rudder units), kp, ki, kd.",
    "type": "object",
    "properties": {name: {"type": "number"} for name in TRACE_FIELDS},
    "required": list(TRACE_FIELDS),
}


MESSAGE = "{" + ", ".join(f'"{name}": %r' for name in TRACE_FIELDS) + "}"  # one JSON message per step


def write_table(frame: pd.DataFrame, path: Path) -> None:
    """Write a DataFrame to Parquet atomically."""
    with atomic_path(path) as temporary:
        frame.to_parquet(temporary, index=False)


def read_table(path: Path) -> pd.DataFrame:
    """Read a Parquet file; RunFileError naming it when missing or damaged."""
    path = Path(path)
    if not path.is_file():
        raise RunFileError(f"{path}: missing")
    try:
        return pd.read_parquet(path)
    except Exception as error:
        raise RunFileError(f"{path}: unreadable Parquet ({error.__class__.__name__}: {error})") from None


def write_traces(traces: dict[str, pd.DataFrame], path: Path) -> None:
    """Write one /<controller>/state topic per trace, a JSON message per step, log_time in sim ns."""
    with atomic_path(path) as temporary, open(temporary, "wb") as stream:
        writer = Writer(stream)
        writer.start(profile="", library="fpid")
        schema = writer.register_schema(name=STATE_SCHEMA["title"], encoding="jsonschema",
                                        data=json.dumps(STATE_SCHEMA).encode())
        for controller, frame in traces.items():
            channel = writer.register_channel(topic=f"/{controller}/state", message_encoding="json",
                                              schema_id=schema)
            values = frame[list(TRACE_FIELDS)].to_numpy(dtype=float)
            if not np.all(np.isfinite(values)):
                raise ValueError(f"{path}: the {controller} trace holds NaN or inf, which JSON cannot carry")
            for sequence, row in enumerate(values.tolist()):
                log_time = int(round(row[0] * 1e9))
                data = (MESSAGE % tuple(row)).encode()  # the bytes json.dumps gives, a third faster
                writer.add_message(channel, log_time=log_time, data=data, publish_time=log_time, sequence=sequence)
        writer.finish()


def read_traces(path: Path) -> dict[str, pd.DataFrame]:
    """Traces back from MCAP: {controller: DataFrame of TRACE_FIELDS}; RunFileError when damaged."""
    path = Path(path)
    if not path.is_file():
        raise RunFileError(f"{path}: missing")
    rows: dict[str, list] = {}
    try:
        with open(path, "rb") as stream:
            reader = make_reader(stream)
            for _, channel, message in reader.iter_messages(log_time_order=False):
                controller = channel.topic.strip("/").split("/")[0]
                rows.setdefault(controller, []).append(json.loads(message.data))
    except Exception as error:
        raise RunFileError(f"{path}: unreadable MCAP ({error.__class__.__name__}: {error})") from None
    return {name: pd.DataFrame(values, columns=list(TRACE_FIELDS)) for name, values in rows.items()}


def write_checkpoint(table: pd.DataFrame, batches: int, digest: str, directory: Path, settings: dict | None = None) -> None:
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


@dataclass
class Run:
    """A run read back: metrics, params, history DataFrames and traces per controller."""

    directory: Path
    metrics: pd.DataFrame
    params: pd.DataFrame
    history: pd.DataFrame
    traces: dict


def read_run(directory) -> Run:
    """Read every file of a run directory; RunFileError naming the first missing or damaged one."""
    directory = Path(directory)
    if not directory.is_dir():
        raise RunFileError(f"{directory}: not a run directory")
    tables = {name: read_table(directory / f"{name}.parquet") for name in TABLES}
    return Run(directory, tables["metrics"], tables["params"], tables["history"],
               read_traces(directory / "traces.mcap"))
