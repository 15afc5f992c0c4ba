"""Run tables: Parquet written atomically and read back with errors naming the file; a whole run read back."""

from dataclasses import dataclass
from pathlib import Path

import pandas as pd

from fpid.store.files import RunFileError, atomic_path
from fpid.store.traces import read_traces

TABLES = ("metrics", "params", "history")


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
