"""Finding runs, reading their configs and overrides, writing reports atomically."""

import argparse
import math
import os
import sys
import tempfile
from pathlib import Path

import pandas as pd
import yaml
from omegaconf import DictConfig, OmegaConf

from fpid.settings.renamed import split_override
from fpid.store.files import RunFileError, RunWriteError, atomic_path


def find_runs(sweep_dir) -> list[Path]:
    """Run directories (holding metrics.parquet) below sweep_dir, in path order."""
    sweep_dir = Path(sweep_dir)
    if not sweep_dir.is_dir():
        raise RunFileError(f"{sweep_dir}: not a directory")
    runs = sorted({path.parent for path in sweep_dir.rglob("metrics.parquet")})
    if not runs:
        raise RunFileError(f"{sweep_dir}: no run directories (no metrics.parquet below it)")
    return runs


def progress(items, description: str, unit: str):
    """items with a tqdm bar on stderr (an analysis command is never silent for long)."""
    from tqdm import tqdm

    return tqdm(items, desc=description, unit=unit, file=sys.stderr, dynamic_ncols=True)


def counter(total: int, description: str, unit: str):
    """A tqdm bar on stderr over a count (update it as work is done)."""
    from tqdm import tqdm

    return tqdm(total=total, desc=description, unit=unit, file=sys.stderr, dynamic_ncols=True)


def run_overrides(run_dir: Path) -> dict[str, str]:
    """The command-line overrides of a run, key -> value text (from .hydra/overrides.yaml)."""
    path = Path(run_dir) / ".hydra" / "overrides.yaml"
    if not path.is_file():
        raise RunFileError(f"{path}: missing")
    pairs = {}
    for item in yaml.safe_load(path.read_text()) or []:
        key, value = split_override(item)
        pairs[key] = value
    return pairs


def run_config(run_dir: Path) -> DictConfig:
    """The composed config a run used (from .hydra/config.yaml)."""
    if not Path(run_dir).is_dir():
        raise RunFileError(f"{run_dir}: not a run directory")
    path = Path(run_dir) / ".hydra" / "config.yaml"
    if not path.is_file():
        jobs = sorted(job.parent.parent for job in Path(run_dir).glob("*/.hydra/config.yaml"))
        if jobs:
            raise RunFileError(f"{run_dir}: a sweep folder of {len(jobs)} runs, not a run; give one of its jobs, "
                               f"e.g. {jobs[0]}")
        raise RunFileError(f"{path}: missing")
    return OmegaConf.load(path)


def variant(cfg, changes: dict) -> DictConfig:
    """A resolved copy of cfg with dotted keys set."""
    copy = OmegaConf.create(OmegaConf.to_container(cfg, resolve=True))
    for key, value in changes.items():
        OmegaConf.update(copy, key, value, force_add=True)
    return copy


def parse_value(text: str):
    """A swept value as a number where it is one, else the text."""
    try:
        return float(text)
    except ValueError:
        return text


def check_writable(folder: Path, command: str) -> None:
    """RunWriteError naming folder's parent when nothing can be written there: checked before any work is done."""
    parent = Path(folder).parent
    try:
        os.rmdir(tempfile.mkdtemp(prefix=".write-check.", dir=parent))
    except OSError as error:
        raise RunWriteError(f"{parent}: cannot write there ({error.strerror or error}); {command} writes "
                            f"{Path(folder).name}/ into it: copy the folder somewhere writable and give that") from None


def write_text(text: str, path: Path) -> None:
    """Write a text file atomically."""
    with atomic_path(path) as temporary:
        Path(temporary).write_text(text)


def write_csv(frame: pd.DataFrame, path: Path) -> None:
    """A recorded input as CSV, floats as their shortest exact text (so they read back bit for bit)."""
    write_text(frame.to_csv(index=False, float_format=lambda value: repr(float(value))), path)


def cell(value) -> str:
    """One table cell: a float to 4 significant digits, a missing value (NaN, None) as '—', else its text."""
    if value is None or (isinstance(value, float) and math.isnan(value)):
        return "—"
    return f"{value:.4g}" if isinstance(value, float) else str(value)


def markdown_table(frame) -> str:
    """A DataFrame as a GitHub markdown table."""
    columns = [str(column) for column in frame.columns]
    lines = ["| " + " | ".join(columns) + " |", "|" + "---|" * len(columns)]
    for row in frame.itertuples(index=False):
        lines.append("| " + " | ".join(cell(value) for value in row) + " |")
    return "\n".join(lines)


def report_errors(command: str, action):
    """Run action(); a bad input or damaged run file becomes one line on stderr and exit code 2."""
    try:
        return action()
    except (ValueError, RunFileError) as error:
        print(f"{command}: error: {error}", file=sys.stderr)
        sys.exit(2)


def simulating(command: str, action):
    """report_errors(command, action) with numba's first compilation announced on stderr (a cold cache costs ~20 s)."""
    from fpid.model.compiling import compile_notice

    with compile_notice(lambda text: print(f"{command}: {text}", file=sys.stderr)):
        return report_errors(command, action)


def helper_module(name: str, command: str, role: str, argv=None) -> None:
    """`python -m analysis.NAME` of a module that is no command: --help says whose part it is; anything else exits 2."""
    parser = argparse.ArgumentParser(prog=f"python -m {name}",
                                     description=f"{name} is not a command of its own: {role}. Run python -m {command} "
                                                 f"(python -m {command} --help).")
    parser.parse_args(argv)
    print(f"{name}: error: not a command of its own ({role}); run python -m {command}", file=sys.stderr)
    sys.exit(2)


if __name__ == "__main__":
    helper_module("analysis.common", "analysis.runs", "the helpers every analysis command shares")
