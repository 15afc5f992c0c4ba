"""python -m analysis.runs [ROOT] [--where QUERY] [--all]: a catalogue of every run below ROOT (default runs/)."""

import argparse
import json
import re
import sys
from pathlib import Path

import pandas as pd
import yaml

from analysis.common import report_errors
from fpid import store
from fpid.names import METRIC_NAMES

SHOWN = ["path", "experiment", "seed", "optimizer", "overrides", "status", "start", "wall_s", "pso_fuzzy_pid.ITAE",
         "pso_fuzzy_pid.Ts", "pso_fuzzy_pid.J", "damaged"]
ROWS = 40  # rows printed without --all
HIDDEN_OVERRIDES = ("hydra", "progress", "figures", "traces", "workers", "debug", "resume", "overwrite")


def natural_key(path) -> list:
    """A path's sort key with its numbers as numbers: optimizers/2 before optimizers/10."""
    return [int(part) if part.isdigit() else part for part in re.split(r"(\d+)", str(path))]


def status_of(run: Path, record: dict) -> str:
    """complete, interrupted, failed or running: run.json's word, or what the files show for older runs."""
    if record.get("status"):
        return record["status"]
    if (run / "metrics.parquet").is_file():
        return "complete"
    return "interrupted" if (run / store.CHECKPOINT).is_file() else "failed"


def read_file(path: Path, reader, damaged: list, default):
    """reader(path) when the file is there; a missing one gives default, an unreadable one is noted in damaged."""
    if not path.is_file():
        return default
    try:
        return reader(path)
    except store.RunFileError as error:  # store names the file itself
        damaged.append(f"{path.name}: {str(error).split(': ', 1)[-1]}")
    except (OSError, ValueError, yaml.YAMLError) as error:  # truncated or corrupt JSON, YAML
        damaged.append(f"{path.name}: unreadable ({error.__class__.__name__}: {error})".replace("\n", " "))
    return default


def shown_overrides(text: str) -> str:
    """The overrides that say what a run is (hydra.* and display flags left out), from the catalogue's text."""
    return " ".join(item for item in str(text or "").split() if item.split("=", 1)[0].lstrip("+~").split(".")[0]
                    not in HIDDEN_OVERRIDES)


def catalogue_row(root: Path, run: Path) -> dict:
    """One run folder as a row: where, what, how it ended, when, each controller's metrics; damaged files named."""
    damaged: list[str] = []
    config = read_file(run / ".hydra" / "config.yaml", lambda path: yaml.safe_load(path.read_text()), damaged, None)
    overrides = read_file(run / ".hydra" / "overrides.yaml", lambda path: yaml.safe_load(path.read_text()), damaged,
                          None) or []
    record = read_file(run / "run.json", lambda path: json.loads(path.read_text()), damaged, None)
    config = config if isinstance(config, dict) else {}
    record = record if isinstance(record, dict) else {}
    row = {"path": str(run.relative_to(root)), "experiment": config.get("experiment_name"),
           "seed": config.get("seed"), "optimizer": (config.get("optimizer") or {}).get("name", "pso"),
           "overrides": " ".join(map(str, overrides)),
           "status": status_of(run, record), "start": record.get("start"), "end": record.get("end"),
           "wall_s": record.get("wall_s"), "git_commit": record.get("git_commit"), "git_dirty": record.get("git_dirty")}
    metrics = read_file(run / "metrics.parquet", store.read_table, damaged, None)
    if metrics is not None and "controller" in metrics:
        for controller, values in metrics.set_index("controller").iterrows():
            for name in (*METRIC_NAMES, "J", "feasible"):
                if name in values:
                    row[f"{controller}.{name}"] = values[name]
    if damaged:
        row.update(status="damaged", damaged="; ".join(damaged))
    return row


def catalogue(root) -> pd.DataFrame:
    """Write ROOT/catalog.parquet: one row per run folder (one holding .hydra/config.yaml) below ROOT, in path order."""
    root = Path(root)
    if not root.is_dir():
        raise store.RunFileError(f"{root}: not a directory")
    runs = sorted({path.parent.parent for path in root.rglob(".hydra/config.yaml")}, key=natural_key)
    if not runs:
        raise store.RunFileError(f"{root}: no run folders (none holds .hydra/config.yaml)")
    table = pd.DataFrame([catalogue_row(root, run) for run in runs])
    if "damaged" not in table:
        table["damaged"] = None
    store.write_table(table, root / "catalog.parquet")
    return table


def main(argv=None) -> None:
    """Command line entry point."""
    parser = argparse.ArgumentParser(prog="python -m analysis.runs", description=__doc__)
    parser.add_argument("root", type=Path, nargs="?", default=Path("runs"), help="where to look (default runs/)")
    parser.add_argument("--where", help="a pandas query on the catalogue, e.g. \"experiment == 'paper'\"; "
                                        "columns with a dot in backticks: `pso_fuzzy_pid.J` < 1.1")
    parser.add_argument("--all", action="store_true", help=f"print every row (without it: the first and last "
                                                           f"{ROWS // 2} of more than {ROWS})")
    args = parser.parse_args(argv)
    table = report_errors("analysis.runs", lambda: catalogue(args.root))
    chosen = report_errors("analysis.runs", lambda: query(table, args.where)) if args.where else table
    columns = [column for column in SHOWN if column in chosen.columns and
               (column != "damaged" or chosen.damaged.notna().any())]
    shown = chosen[columns].assign(overrides=chosen.overrides.map(shown_overrides))
    print(shown.to_string(index=False, max_rows=None if args.all else ROWS))
    hidden = 0 if args.all or len(shown) <= ROWS else len(shown) - ROWS
    print(f"{len(chosen)} of {len(table)} runs" + (f" ({hidden} rows not printed: --all prints every row)"
                                                   if hidden else "")
          + f"; catalogue written to {args.root / 'catalog.parquet'}")
    for _, row in chosen[chosen.status == "damaged"].iterrows():
        print(f"analysis.runs: {args.root / row.path}: damaged ({row.damaged}); catalogued with what could be read",
              file=sys.stderr)


def query(table: pd.DataFrame, text: str) -> pd.DataFrame:
    """Rows matching a pandas query; ValueError naming --where on a bad one."""
    try:
        return table.query(text)
    except Exception as error:  # pandas raises many kinds for a bad expression
        raise ValueError(f"--where: {text!r} is not a query on the catalogue ({error.__class__.__name__}: {error})") \
            from None


if __name__ == "__main__":
    main()
