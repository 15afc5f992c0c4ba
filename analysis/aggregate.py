"""python -m analysis.aggregate SWEEP_DIR: seeds and sweeps -> aggregate.parquet, figures, report.md."""

import argparse
import json
import sys
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np
import pandas as pd
from omegaconf import OmegaConf

from analysis.common import (
    find_runs,
    markdown_table,
    parse_value,
    progress,
    report_errors,
    run_overrides,
    write_text,
)
from analysis.runs import status_of
from fpid import store
from fpid.names import METRIC_COLUMNS, METRIC_NAMES
from fpid.paper import PAPER
from fpid.settings.settings import Settings
from fpid.store.captions import LABELS
from fpid.store.figures import UNITS, save
from fpid.store.files import RunFileError
from fpid.store.report import paper_condition

DEFAULT = "(not set)"  # the label of a swept key a run did not override
WRITTEN = ("aggregate.parquet", "metrics_across_runs.png", "convergence_band.png", "report.md")  # into SWEEP_DIR
IGNORED_KEYS = ("seed", "resume", "overwrite", "workers", "progress", "debug", "figures", "traces")  # change no result


def collect(sweep_dir) -> tuple[pd.DataFrame, pd.DataFrame, list[str]]:
    """Long metrics (one row per run, controller, metric), best-J curves, and the swept keys."""
    runs = find_runs(sweep_dir)
    for job in sorted(path.parent.parent for path in Path(sweep_dir).rglob(".hydra/config.yaml")):
        if job not in runs:  # a job that left no results: name it rather than drop it silently
            record = json.loads((job / "run.json").read_text()) if (job / "run.json").is_file() else {}
            print(f"analysis.aggregate: {job}: no metrics.parquet ({status_of(job, record)}); left out",
                  file=sys.stderr)
    overrides = [run_overrides(run) for run in runs]
    keys = sorted({key for pairs in overrides for key in pairs})
    swept = [key for key in keys if not key.startswith("hydra") and key not in IGNORED_KEYS
             and len({pairs.get(key) for pairs in overrides}) > 1]
    values = {key: [parse_value(pairs[key]) if key in pairs else DEFAULT for pairs in overrides] for key in swept}
    for key, column in values.items():  # a key some runs do not set, or that is not a number: text throughout
        if not all(isinstance(value, float) for value in column):
            values[key] = [str(value) for value in column]
    long_rows, curves = [], []
    for index, (run, pairs) in enumerate(progress(list(zip(runs, overrides)), f"reading {sweep_dir}", "run")):
        labels = {key: values[key][index] for key in swept}
        key = run_key(Path(sweep_dir), run)
        seed = parse_value(pairs.get("seed", "0"))
        comparable = is_paper_condition(run)
        metrics = store.read_table(run / "metrics.parquet")
        for row in metrics.itertuples(index=False):
            for metric in [name for name in METRIC_NAMES + ("J", "stable") if name in metrics.columns]:
                long_rows.append({**labels, "run": key, "seed": seed, "controller": row.controller,
                                  "metric": metric, "value": float(getattr(row, metric)),
                                  "paper_condition": comparable})
        history = store.read_table(run / "history.parquet")
        best = history.J.cummin().to_numpy()
        curves.append(pd.DataFrame({**labels, "run": key, "evaluation": np.arange(1, best.size + 1),
                                    "best_J": best}))
    return pd.DataFrame(long_rows), pd.concat(curves, ignore_index=True), swept


def run_key(root: Path, run: Path) -> str:
    """A run's name in the tables: its path below the root, unique across sweeps ('0' of two sweeps is not)."""
    return str(run.relative_to(root)) if run != root else run.name


def is_paper_condition(run: Path) -> bool:
    """True when the run's config is the paper's condition (1 m step at t = 1 s, nominal plant); False without one."""
    path = run / ".hydra" / "config.yaml"
    if not path.is_file():
        return False
    try:
        return paper_condition(Settings.parse(OmegaConf.load(path))) is None
    except ValueError:
        return False


def summarise(long: pd.DataFrame, swept: list[str]) -> pd.DataFrame:
    """mean, std (ddof = 1), min, max, n per swept values, controller and metric."""
    grouped = long.groupby(swept + ["controller", "metric"], sort=False).value
    table = grouped.agg(mean="mean", std=lambda v: v.std(ddof=1), min="min", max="max", n="count").reset_index()
    return table[["controller", "metric", "mean", "std", "min", "max", "n"] + swept]


def condition_labels(frame: pd.DataFrame, swept: list[str], short: bool = False) -> pd.Series:
    """One label per row naming its swept values ('all runs' when nothing is swept); short: keys' last parts."""
    if not swept:
        return pd.Series("all runs", index=frame.index)
    names = [key.rsplit(".", 1)[-1] if short else key for key in swept]
    return frame[swept].astype(str).apply(lambda row: ", ".join(f"{k}={v}" for k, v in zip(names, row)), axis=1)


ROWS_PER_CONDITION = 4  # up to this many conditions a row of panels each; beyond, one panel per metric


def unstable_runs(long: pd.DataFrame) -> set:
    """(run, controller) pairs whose response was not stable (run: the path below the root, unique)."""
    verdicts = long[(long.metric == "stable") & (long.value == 0.0)]
    return set(zip(verdicts.run, verdicts.controller))


def runs_label(count: int) -> str:
    """'1 run', '3 runs'."""
    return f"{count} run{'' if count == 1 else 's'}"


def strip_points(axis, picked: pd.DataFrame, centre: float, colour: str, unstable: set, rng, label=None) -> None:
    """One controller's values of one metric across runs at x = centre (x: not stable), the mean as a bar."""
    values = picked.value.to_numpy()
    bad = np.array([key in unstable for key in zip(picked.run, picked.controller)], dtype=bool)
    x = centre + rng.uniform(-0.1, 0.1, values.size)
    axis.scatter(x[~bad], values[~bad], s=14, alpha=0.7, color=colour, label=label)
    if bad.any():
        axis.scatter(x[bad], values[bad], s=24, marker="x", color="red")
    if values.size:
        axis.hlines(values.mean(), centre - 0.15, centre + 0.15, color="k")


def strip_figure(long: pd.DataFrame, swept: list[str]):
    """Each metric per controller and condition across runs (points; red x: not stable), the mean (bar); never pooled.

    Up to ROWS_PER_CONDITION conditions: a row of metric panels per condition. Beyond: one panel per metric with
    the conditions along its x axis, so that a large grid stays readable.
    """
    long = long.assign(condition=condition_labels(long, swept))
    unstable = unstable_runs(long)
    conditions = list(dict.fromkeys(long.condition))
    controllers = list(dict.fromkeys(long.controller))
    rng = np.random.default_rng(0)
    if len(conditions) > ROWS_PER_CONDITION:
        return condition_axis_figure(long, swept, conditions, controllers, unstable, rng)
    metrics = list(METRIC_COLUMNS)
    figure, axes = plt.subplots(len(conditions), len(metrics), figsize=(3.2 * len(metrics), 3.0 * len(conditions)),
                                squeeze=False)
    for r, condition in enumerate(conditions):
        runs = long[long.condition == condition].run.nunique()
        for axis, metric in zip(axes[r], metrics):
            for index, controller in enumerate(controllers):
                picked = long[(long.metric == metric) & (long.controller == controller) & (long.condition == condition)]
                strip_points(axis, picked, index, f"C{index}", unstable, rng)
            axis.set_xticks(range(len(controllers)), [c.replace("_", "\n") for c in controllers], fontsize=8)
            axis.set_ylabel(UNITS[metric], fontsize=8)
            axis.grid(alpha=0.3)
        axes[r, 0].set_title(f"{condition} ({runs_label(runs)})", fontsize=9, loc="left")
    figure.suptitle("Metrics across runs: points are runs, bars their mean, red x not stable", fontsize=10)
    figure.tight_layout()
    return figure


def condition_axis_figure(long: pd.DataFrame, swept: list[str], conditions: list, controllers: list, unstable: set,
                          rng):
    """One panel per metric, conditions along x, controllers side by side in each condition."""
    metrics = list(METRIC_COLUMNS)
    width = max(8.0, 0.9 * len(conditions) + 2.0)
    figure, axes = plt.subplots(len(metrics), 1, figsize=(width, 2.1 * len(metrics) + 1.5), sharex=True)
    offsets = np.linspace(-0.3, 0.3, len(controllers)) if len(controllers) > 1 else np.zeros(1)
    for axis, metric in zip(axes, metrics):
        for index, controller in enumerate(controllers):
            for position, condition in enumerate(conditions):
                picked = long[(long.metric == metric) & (long.controller == controller) & (long.condition == condition)]
                label = LABELS.get(controller, controller) if position == 0 and metric == metrics[0] else None
                strip_points(axis, picked, position + offsets[index], f"C{index}", unstable, rng, label)
        axis.set_ylabel(UNITS[metric], fontsize=8)
        axis.grid(alpha=0.3, axis="y")
        for boundary in range(len(conditions) - 1):
            axis.axvline(boundary + 0.5, color="0.6", lw=0.6)
    runs = long.groupby("condition", sort=False).run.nunique()
    firsts = long.drop_duplicates("condition")
    short = dict(zip(firsts.condition, condition_labels(firsts, swept, short=True)))
    axes[-1].set_xticks(range(len(conditions)), [f"{short[c]}\n({runs_label(runs[c])})" for c in conditions],
                        rotation=30, ha="right", rotation_mode="anchor", fontsize=7)
    axes[-1].set_xlabel("condition (" + ", ".join(swept) + ")", fontsize=8)
    axes[0].legend(fontsize=8, ncol=len(controllers), loc="lower left", bbox_to_anchor=(0.0, 1.02))
    figure.suptitle(f"Metrics across runs in {len(conditions)} conditions: points are runs, bars their mean, "
                    "red x not stable", fontsize=10)
    figure.tight_layout()
    return figure


def convergence_band_figure(curves: pd.DataFrame, swept: list[str]):
    """Best J against evaluations: mean with a min-max band across runs, one band per condition."""
    curves = curves.assign(condition=condition_labels(curves, swept))
    figure, axis = plt.subplots(figsize=(7, 4))
    for condition, group in curves.groupby("condition", sort=False):
        by_step = group.groupby("evaluation").best_J
        mean, low, high = by_step.mean(), by_step.min(), by_step.max()
        axis.fill_between(mean.index, low, high, alpha=0.25)
        axis.plot(mean.index, mean, label=f"{condition} ({runs_label(group.run.nunique())})")
    axis.set(xlabel="closed-loop evaluations", ylabel="best J (eq. 7, each condition's own baseline)",
             title="Convergence: mean and min-max across runs")
    axis.grid(alpha=0.3)
    axis.legend(fontsize=7)
    return figure


def report(table: pd.DataFrame, swept: list[str], n_runs: int, comparable: dict) -> str:
    """report.md: mean ± std tables per swept setting; the paper's values beside groups of its own condition."""
    lines = [f"# Sweep aggregate ({n_runs} runs)", "",
             "Mean ± std (ddof = 1) over runs (a single run shows its value); the paper's single run beside "
             "groups whose condition is the paper's (1 m step at t = 1 s, nominal plant, no disturbance).", ""]
    groups = table.groupby(swept, sort=False) if swept else [((), table)]
    for values, group in groups:
        key = values if isinstance(values, tuple) else (values,)
        if swept:
            values = values if isinstance(values, tuple) else (values,)
            lines += [f"## {', '.join(f'{k} = {v}' for k, v in zip(swept, values))}", ""]
        rows = []
        for controller in dict.fromkeys(group.controller):
            cells = {"controller": controller}
            for metric in METRIC_COLUMNS:
                hit = group[(group.controller == controller) & (group.metric == metric)].iloc[0]
                spread = "" if hit["n"] < 2 else f" ± {hit['std']:.2g}"
                cells[metric] = f"{hit['mean']:.4g}{spread}"
            verdict = group[(group.controller == controller) & (group.metric == "stable")]
            if not verdict.empty:
                cells["stable"] = f"{verdict['mean'].iloc[0] * 100:.0f} % of runs"
            cells["n"] = str(int(hit["n"]))
            rows.append(cells)
        if comparable.get(key, False):
            for controller, values_paper in PAPER.items():
                rows.append({"controller": f"paper {controller}",
                             **{m: f"{values_paper[m]:.4g}" for m in METRIC_COLUMNS},
                             **({"stable": "-"} if "stable" in rows[0] else {}), "n": "1"})
        lines += [markdown_table(pd.DataFrame(rows)), ""]
    lines += ["![metrics across runs](metrics_across_runs.png)", "", "![convergence](convergence_band.png)", ""]
    return "\n".join(lines)


def aggregate(sweep_dir) -> pd.DataFrame:
    """Write aggregate.parquet, the figures and report.md into sweep_dir; the table back."""
    sweep_dir = Path(sweep_dir)
    if (sweep_dir / "metrics.parquet").is_file():
        raise RunFileError(f"{sweep_dir}: one run, not a sweep; give the folder of a sweep (or of several runs), "
                           f"e.g. {sweep_dir.parent}; a single run's table is in its run.log")
    long, curves, swept = collect(sweep_dir)
    table = summarise(long, swept)
    table_file, strips, bands, text_file = WRITTEN
    store.write_table(table, sweep_dir / table_file)
    save(strip_figure(long, swept), sweep_dir / strips)
    save(convergence_band_figure(curves, swept), sweep_dir / bands)
    if swept:
        flags = long.groupby(swept, sort=False).paper_condition.all().items()
        comparable = {key if isinstance(key, tuple) else (key,): bool(flag) for key, flag in flags}
    else:
        comparable = {(): bool(long.paper_condition.all())}
    write_text(report(table, swept, long.run.nunique(), comparable), sweep_dir / text_file)
    return table


def main(argv=None) -> None:
    """Command line entry point."""
    parser = argparse.ArgumentParser(prog="python -m analysis.aggregate", description=__doc__)
    parser.add_argument("sweep_dir", type=Path)
    args = parser.parse_args(argv)
    table = report_errors("analysis.aggregate", lambda: aggregate(args.sweep_dir))
    print(f"{len(table)} rows; written to {args.sweep_dir}: {', '.join(WRITTEN)}")


if __name__ == "__main__":
    main()
