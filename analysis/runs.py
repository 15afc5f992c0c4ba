"""python -m analysis.runs [ROOT] [--where QUERY]: a catalogue of every run below ROOT (default runs/)."""

import argparse
import json
from pathlib import Path

import pandas as pd
import yaml

from analysis.common import report_errors
from fpid import store
from fpid.names import METRIC_NAMES

SHOWN = ["path", "experiment", "seed", "optimizer", "status", "start", "wall_s", "pso_fuzzy_pid.ITAE",
         "pso_fuzzy_pid.Ts", "pso_fuzzy_pid.J"]


def status_of(run: Path, record: dict) -> str:
    """complete, interrupted, failed or running: run.json's word, or what the files show for older runs."""
    if record.get("status"):
        return record["status"]
    if (run / "metrics.parquet").is_file():
        return "complete"
    return "interrupted" if (run / store.CHECKPOINT).is_file() else "failed"


def catalogue_row(root: Path, run: Path) -> dict:
    """One run folder as a row: where, what, how it ended, when, and each controller's metrics."""
    config = yaml.safe_load((run / ".hydra" / "config.yaml").read_text()) or {}
    overrides = yaml.safe_load((run / ".hydra" / "overrides.yaml").read_text()) or [] \
        if (run / ".hydra" / "overrides.yaml").is_file() else []
    record = json.loads((run / "run.json").read_text()) if (run / "run.json").is_file() else {}
    row = {"path": str(run.relative_to(root)), "experiment": config.get("experiment_name"),
           "seed": config.get("seed"), "optimizer": (config.get("optimizer") or {}).get("name", "pso"),
           "overrides": " ".join(overrides), "status": status_of(run, record), "start": record.get("start"),
           "end": record.get("end"), "wall_s": record.get("wall_s"),
           "git_commit": record.get("git_commit"), "git_dirty": record.get("git_dirty")}
    if (run / "metrics.parquet").is_file():
        metrics = store.read_table(run / "metrics.parquet").set_index("controller")
        for controller, values in metrics.iterrows():
            for name in (*METRIC_NAMES, "J", "feasible"):
                if name in values:
                    row[f"{controller}.{name}"] = values[name]
    return row


def catalogue(root) -> pd.DataFrame:
    """Write ROOT/catalog.parquet: one row per run folder (one holding .hydra/config.yaml) below ROOT."""
    root = Path(root)
    if not root.is_dir():
        raise store.RunFileError(f"{root}: not a directory")
    runs = sorted(path.parent.parent for path in root.rglob(".hydra/config.yaml"))
    if not runs:
        raise store.RunFileError(f"{root}: no run folders (none holds .hydra/config.yaml)")
    table = pd.DataFrame([catalogue_row(root, run) for run in runs])
    store.write_table(table, root / "catalog.parquet")
    return table


def main(argv=None) -> None:
    """Command line entry point."""
    parser = argparse.ArgumentParser(prog="python -m analysis.runs", description=__doc__)
    parser.add_argument("root", type=Path, nargs="?", default=Path("runs"), help="where to look (default runs/)")
    parser.add_argument("--where", help="a pandas query on the catalogue, e.g. \"experiment == 'paper'\"; "
                                        "columns with a dot in backticks: `pso_fuzzy_pid.J` < 1.1")
    args = parser.parse_args(argv)
    table = report_errors("analysis.runs", lambda: catalogue(args.root))
    chosen = report_errors("analysis.runs", lambda: query(table, args.where)) if args.where else table
    shown = chosen[[column for column in SHOWN if column in chosen.columns]]
    print(shown.to_string(index=False, max_rows=40))
    print(f"{len(chosen)} of {len(table)} runs; catalogue written to {args.root / 'catalog.parquet'}")


def query(table: pd.DataFrame, text: str) -> pd.DataFrame:
    """Rows matching a pandas query; ValueError naming --where on a bad one."""
    try:
        return table.query(text)
    except Exception as error:  # pandas raises many kinds for a bad expression
        raise ValueError(f"--where: {text!r} is not a query on the catalogue ({error.__class__.__name__}: {error})") \
            from None


if __name__ == "__main__":
    main()
