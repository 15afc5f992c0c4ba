"""python -m analysis.optimizers SWEEP_DIR [--reference DIR ...]: optimizers compared at equal budget."""

import argparse
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np
import pandas as pd

from analysis.common import find_runs, markdown_table, report_errors, run_config, write_text
from fpid import store
from fpid.names import PARAMETER_NAMES
from fpid.store.figures import save

TARGETS = (1e-2, 1e-3)  # relative gaps to J*: a run reaches J* (1 + gap)


def target_label(gap: float) -> str:
    """Column name of the evaluations needed to reach J* (1 + gap)."""
    return f"evaluations to J*(1+{gap:g})"


def run_row(run: Path) -> tuple[dict, np.ndarray]:
    """One run's summary and its best-feasible-J-so-far curve (inf until the first feasible evaluation)."""
    cfg = run_config(run)
    history = store.read_table(run / "history.parquet")
    timing = store.read_table(run / "timing.parquet")
    feasible_J = np.where(history.feasible.to_numpy(), history.J.to_numpy(), np.inf)
    curve = np.minimum.accumulate(feasible_J)
    best = int(np.argmin(feasible_J)) if np.isfinite(curve[-1]) else int(np.argmin(history.J.to_numpy()))
    row = {"run": str(run), "optimizer": str(history.optimizer.iloc[0]), "seed": int(cfg.seed),
           "budget": int(cfg.optimizer.budget), "evaluations": len(history), "best J": float(history.J.iloc[best]),
           "feasible": bool(history.feasible.iloc[best]),
           **{name: float(history[name].iloc[best]) for name in PARAMETER_NAMES},
           "evaluate s": float(timing.evaluate_s.sum()), "ask+tell s": float(timing.ask_tell_s.sum()),
           "ask+tell share (median batch)": float((timing.ask_tell_s / timing.evaluate_s).median())}
    row["wall s"] = row["evaluate s"] + row["ask+tell s"]
    return row, curve


def collect(directories) -> tuple[pd.DataFrame, dict]:
    """Rows of every run below the directories and their curves, keyed by run path."""
    rows, curves = [], {}
    for directory in directories:
        for run in find_runs(directory):
            row, curve = run_row(run)
            rows.append(row)
            curves[row["run"]] = curve
    return pd.DataFrame(rows), curves


def reach(curve: np.ndarray, level: float) -> float:
    """Evaluations until the curve is at or below level (NaN if never)."""
    hits = np.flatnonzero(curve <= level)
    return float(hits[0] + 1) if hits.size else np.nan


def with_targets(table: pd.DataFrame, curves: dict, best: float) -> pd.DataFrame:
    """The table with the evaluations each run needed to reach each target."""
    table = table.copy()
    for gap in TARGETS:
        table[target_label(gap)] = [reach(curves[run], best * (1 + gap)) for run in table.run]
    return table


def ecdf_figure(study: pd.DataFrame, budget: int):
    """Share of runs that reached each target against evaluations, one line per optimizer (COCO style)."""
    figure, axes = plt.subplots(1, len(TARGETS), figsize=(12, 4), sharey=True)
    grid = np.unique(np.geomspace(1, budget, 200).round())
    for axis, gap in zip(axes, TARGETS):
        for name, group in study.groupby("optimizer", sort=False):
            needed = group[target_label(gap)].to_numpy()
            share = [(np.nan_to_num(needed, nan=np.inf) <= value).mean() for value in grid]
            axis.step(grid, share, where="post", label=f"{name} ({len(group)} runs)")
        axis.set(xscale="log", xlabel="closed-loop evaluations", title=f"target J* (1 + {gap:g})")
        axis.grid(alpha=0.3)
    axes[0].set_ylabel("share of runs that reached the target")
    axes[0].legend(fontsize=8)
    figure.tight_layout()
    return figure


def best_figure(study: pd.DataFrame, best: float):
    """Best J of each run per optimizer, with J* and the 1e-3 target."""
    figure, axis = plt.subplots(figsize=(8, 4))
    rng = np.random.default_rng(0)
    names = list(dict.fromkeys(study.optimizer))
    for index, name in enumerate(names):
        values = study[study.optimizer == name]["best J"].to_numpy()
        axis.scatter(index + rng.uniform(-0.15, 0.15, values.size), values, s=14, alpha=0.7)
    axis.axhline(best, color="k", lw=0.8, label=f"J* = {best:.5f}")
    axis.axhline(best * (1 + 1e-3), color="k", ls="--", lw=0.8, label="J* (1 + 1e-3)")
    axis.set_xticks(range(len(names)), names)
    axis.set(ylabel="best J (eq. 7, dimensionless)", title="Best J per run at the study's budget")
    axis.grid(alpha=0.3)
    axis.legend(fontsize=8)
    return figure


def basins_figure(study: pd.DataFrame):
    """Each run's best Ku against its best Kp0: which basin it ended in."""
    figure, axis = plt.subplots(figsize=(7, 4.5))
    for name, group in study.groupby("optimizer", sort=False):
        axis.scatter(group.kp0, group.ku, s=18, alpha=0.7, label=name)
    axis.set(xlabel="best Kp0", ylabel="best Ku (0: plain PID)", title="Where each run ended")
    axis.grid(alpha=0.3)
    axis.legend(fontsize=8)
    return figure


def summary(study: pd.DataFrame) -> pd.DataFrame:
    """Per optimizer: runs, share reaching each target, best J quartiles, evaluations to 1e-3, own-time share."""
    rows = []
    for name, group in study.groupby("optimizer", sort=False):
        row = {"optimizer": name, "runs": len(group)}
        for gap in TARGETS:
            row[f"reached 1+{gap:g}"] = f"{int(group[target_label(gap)].notna().sum())}/{len(group)}"
        row.update({"median best J": group["best J"].median(), "worst best J": group["best J"].max(),
                    "median evaluations to 1+0.001": group[target_label(1e-3)].median(),
                    "ask+tell / evaluate (median batch)": group["ask+tell share (median batch)"].median(),
                    "median wall s": group["wall s"].median(), "runs in the fuzzy basin (Ku > 0.5)":
                    int((group.ku > 0.5).sum())})
        rows.append(row)
    return pd.DataFrame(rows)


def report(study: pd.DataFrame, references: pd.DataFrame, star: pd.Series) -> str:
    """report.md of the study."""
    lines = ["# Optimizers at equal budget", "",
             f"J* = {star['best J']:.6f}: the best feasible J of any run, the long reference runs included, found by "
             f"{star.optimizer} (seed {star.seed}, budget {star.budget}) at "
             + ", ".join(f"{name} = {star[name]:.4g}" for name in PARAMETER_NAMES) + ".", "",
             "A run reaches a target when its best feasible J so far is at or below J* (1 + gap).", "",
             "## At the study's budget", "", markdown_table(summary(study)), ""]
    if len(references):
        columns = ["optimizer", "seed", "budget", "best J", "feasible", *PARAMETER_NAMES,
                   target_label(1e-3), "wall s"]
        lines += ["## Reference runs", "", markdown_table(references[columns]), ""]
    lines += ["![ECDF](ecdf.png)", "", "![best J](best_j.png)", "", "![basins](basins.png)", ""]
    return "\n".join(lines)


def optimizers(sweep_dir, reference_dirs=()) -> pd.DataFrame:
    """Write SWEEP_DIR/optimizers/{optimizers.parquet, report.md, ecdf.png, best_j.png, basins.png}; the table."""
    sweep_dir = Path(sweep_dir)
    study, curves = collect([sweep_dir])
    references, reference_curves = collect(reference_dirs) if reference_dirs else (study.iloc[:0], {})
    everything = pd.concat([study, references], ignore_index=True)
    feasible = everything[everything.feasible]
    if feasible.empty:
        raise ValueError(f"{sweep_dir}: no run found a feasible point, so J* is undefined")
    star = feasible.loc[feasible["best J"].idxmin()]
    study = with_targets(study, curves, star["best J"])
    references = with_targets(references, reference_curves, star["best J"])
    out = sweep_dir / "optimizers"
    store.write_table(study, out / "optimizers.parquet")
    if len(references):
        store.write_table(references, out / "references.parquet")
    save(ecdf_figure(study, int(study.budget.max())), out / "ecdf.png")
    save(best_figure(study, star["best J"]), out / "best_j.png")
    save(basins_figure(study), out / "basins.png")
    write_text(report(study, references, star), out / "report.md")
    return study


def main(argv=None) -> None:
    """Command line entry point."""
    parser = argparse.ArgumentParser(prog="python -m analysis.optimizers", description=__doc__)
    parser.add_argument("sweep_dir", type=Path, help="a multirun over optimizer=... and seed=...")
    parser.add_argument("--reference", type=Path, nargs="*", default=[],
                        help="folders of long reference runs: they count for J*, not in the comparison")
    args = parser.parse_args(argv)
    study = report_errors("analysis.optimizers", lambda: optimizers(args.sweep_dir, args.reference))
    print(markdown_table(summary(study)))
    print(f"written to {args.sweep_dir / 'optimizers'} (optimizers.parquet, report.md, ecdf.png, best_j.png, "
          "basins.png)")


if __name__ == "__main__":
    main()
