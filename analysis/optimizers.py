"""python -m analysis.optimizers SWEEP_DIR [--reference DIR ...]: optimizers compared at equal budget."""

import argparse
import hashlib
import json
import sys
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np
import pandas as pd

from analysis.common import find_runs, markdown_table, progress, report_errors, run_config, write_text
from analysis.run_length import TARGETS, budget_table, gap_text, run_length_figure, target_label
from fpid import store
from fpid.names import PARAMETER_NAMES
from fpid.settings.digest import settings_record
from fpid.settings.settings import Settings
from fpid.store.figures import save

WRITTEN = ("optimizers.parquet", "references.parquet", "report.md", "ecdf.png", "best_j.png", "basins.png",
           "run_length.png")


def problem_digest(cfg) -> str:
    """What J* belongs to: the run's settings without optimizer, seed and workers, hashed (8 hex digits)."""
    record = settings_record(Settings.parse(cfg))
    for key in ("optimizer", "seed"):
        record.pop(key)
    return hashlib.sha256(json.dumps(record, sort_keys=True).encode()).hexdigest()[:8]


def run_row(run: Path) -> tuple[dict, np.ndarray]:
    """One run's summary and its best-feasible-J-so-far curve (inf until the first feasible evaluation)."""
    cfg = run_config(run)
    history = store.read_table(run / "history.parquet")
    timing = store.read_table(run / "timing.parquet")
    feasible_J = np.where(history.feasible.to_numpy(), history.J.to_numpy(), np.inf)
    curve = np.minimum.accumulate(feasible_J)
    best = int(np.argmin(feasible_J)) if np.isfinite(curve[-1]) else int(np.argmin(history.J.to_numpy()))
    row = {"run": str(run), "experiment": str(cfg.get("experiment_name", "default")), "problem": problem_digest(cfg),
           "optimizer": str(history.optimizer.iloc[0]), "seed": int(cfg.seed),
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
        for run in progress(find_runs(directory), f"reading {directory}", "run"):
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


def group_label(experiment: str, budget: int, problem: str, ambiguous: bool) -> str:
    """A comparison group's name: experiment and budget (and the problem's digest when a name is shared)."""
    return f"{experiment}{f' [{problem}]' if ambiguous else ''}, budget {budget}"


def judge(study: pd.DataFrame, references: pd.DataFrame) -> dict:
    """Per problem: J*'s row and what it was judged against (the reference runs, or only the study's own runs)."""
    stars = {}
    for problem, runs in study.groupby("problem", sort=False):
        long = references[(references.problem == problem) & references.feasible]
        pool = pd.concat([runs[runs.feasible], long], ignore_index=True)
        if pool.empty:
            raise ValueError(f"experiment {runs.experiment.iloc[0]}: no run found a feasible point, so J* is undefined")
        star = pool.loc[pool["best J"].idxmin()]
        found = f"{star.optimizer} (seed {star.seed}, budget {star.budget})"
        if long.empty:
            source = (f"the best of these {len(runs)} runs themselves, found by {found}: no --reference run of this "
                      "problem, so 'within' counts only say how close the runs came to the best of them")
        else:
            source = (f"the best of {len(long)} reference runs and these {len(runs)} runs, found by {found}")
        stars[problem] = {"star": star, "source": source, "own": long.empty, "experiment": runs.experiment.iloc[0]}
    return stars


def ecdf_figure(groups: list[tuple[str, pd.DataFrame]]):
    """Share of runs that reached each target against evaluations, one line per optimizer, a row per group."""
    figure, axes = plt.subplots(len(groups), len(TARGETS), figsize=(12, 4 * len(groups)), sharey=True, squeeze=False)
    for row, (label, study) in zip(axes, groups):
        grid = np.unique(np.geomspace(1, int(study.budget.max()), 200).round())
        for axis, gap in zip(row, TARGETS):
            for name, group in study.groupby("optimizer", sort=False):
                needed = group[target_label(gap)].to_numpy()
                share = [(np.nan_to_num(needed, nan=np.inf) <= value).mean() for value in grid]
                axis.step(grid, share, where="post", label=f"{name} ({len(group)} runs)")
            axis.set(xscale="log", xlabel="closed-loop evaluations", title=f"{label}: within {gap_text(gap)} of J*")
            axis.grid(alpha=0.3)
        row[0].set_ylabel("share of runs that reached the target")
        row[0].legend(fontsize=8)
    figure.tight_layout()
    return figure


def best_figure(groups: list[tuple[str, pd.DataFrame]], stars: list[float]):
    """Best J of each run per optimizer, with J* and the 0.1 % target, a panel per group."""
    figure, axes = plt.subplots(len(groups), 1, figsize=(8, 4 * len(groups)), squeeze=False)
    rng = np.random.default_rng(0)
    for axis, (label, study), best in zip(axes[:, 0], groups, stars):
        names = list(dict.fromkeys(study.optimizer))
        for index, name in enumerate(names):
            values = study[study.optimizer == name]["best J"].to_numpy()
            axis.scatter(index + rng.uniform(-0.15, 0.15, values.size), values, s=14, alpha=0.7)
        axis.axhline(best, color="k", lw=0.8, label=f"J* = {best:.5f}")
        axis.axhline(best * (1 + 1e-3), color="k", ls="--", lw=0.8, label="J* + 0.1 %")
        axis.set_xticks(range(len(names)), names)
        axis.set(ylabel="best J (eq. 7, dimensionless)", title=f"Best J per run: {label}")
        axis.grid(alpha=0.3)
        axis.legend(fontsize=8)
    figure.tight_layout()
    return figure


def basins_figure(groups: list[tuple[str, pd.DataFrame]]):
    """Each run's best Ku against its best Kp0 (which basin it ended in); runs at one point drawn side by side."""
    figure, axes = plt.subplots(len(groups), 1, figsize=(7, 4.5 * len(groups)), squeeze=False)
    markers = "osD^vP*X"
    for axis, (label, study) in zip(axes[:, 0], groups):
        names = list(dict.fromkeys(study.optimizer))
        for index, name in enumerate(names):
            group = study[study.optimizer == name]
            axis.scatter(group.kp0, group.ku, s=40, marker=markers[index % len(markers)], facecolor="none",
                         edgecolor=f"C{index}", lw=1.1, label=f"{name} ({len(group)})")
        annotate_clusters(axis, study)
        axis.set(xlabel="best Kp0", ylabel="best Ku (0: plain PID)",
                 title=f"Where each run ended: {label}")
        axis.grid(alpha=0.3)
        axis.legend(fontsize=8)
    figure.tight_layout()
    return figure


def clusters(study: pd.DataFrame, radius: float = 0.03) -> list[pd.DataFrame]:
    """Groups of runs within radius of a group's first run in (kp0, ku), each scaled to its span; largest first."""
    x = (study.kp0 - study.kp0.min()) / max(float(np.ptp(study.kp0)), 1e-12)
    y = (study.ku - study.ku.min()) / max(float(np.ptp(study.ku)), 1e-12)
    left, found = list(study.index), []
    while left:
        first = left[0]
        near = [index for index in left if np.hypot(x[index] - x[first], y[index] - y[first]) <= radius]
        found.append(study.loc[near])
        left = [index for index in left if index not in near]
    return sorted(found, key=len, reverse=True)


def annotate_clusters(axis, study: pd.DataFrame, smallest: int = 4) -> None:
    """Name how many runs (of which optimizers) sit at one point, for every cluster of `smallest` runs or more."""
    middle, level = (study.kp0.min() + study.kp0.max()) / 2, (study.ku.min() + study.ku.max()) / 2
    for number, cell in enumerate(group for group in clusters(study) if len(group) >= smallest):
        counts = ", ".join(f"{name} {count}" for name, count in cell.optimizer.value_counts().items())
        x, y = cell.kp0.mean(), cell.ku.mean()
        right, above = x > middle, y <= level  # the label towards the middle of the axes
        rise = (12 + 12 * number) * (1 if above else -1)
        axis.annotate(f"{len(cell)} runs here: {counts}", (x, y), xytext=(-10 if right else 10, rise),
                      textcoords="offset points", fontsize=7, ha="right" if right else "left",
                      arrowprops={"arrowstyle": "-", "lw": 0.5, "color": "0.4"},
                      bbox={"boxstyle": "round,pad=0.2", "fc": "white", "alpha": 0.85, "lw": 0})


def median_reach(needed: pd.Series) -> float:
    """Median evaluations to a target, a run that never reached it counting as infinitely many (NaN: over half)."""
    value = float(np.median(needed.fillna(np.inf).to_numpy()))
    return value if np.isfinite(value) else np.nan


def summary(study: pd.DataFrame) -> pd.DataFrame:
    """Per optimizer: runs, share within each target, best J quartiles, evaluations to 0.1 %, own-time share."""
    rows = []
    for name, group in study.groupby("optimizer", sort=False):
        row = {"optimizer": name, "runs": len(group)}
        for gap in TARGETS:
            row[f"within {gap_text(gap)} of J*"] = f"{int(group[target_label(gap)].notna().sum())}/{len(group)}"
        row.update({"median best J": group["best J"].median(), "worst best J": group["best J"].max(),
                    "median evaluations to within 0.1 %": median_reach(group[target_label(1e-3)]),
                    "ask+tell / evaluate (median batch)": group["ask+tell share (median batch)"].median(),
                    "median wall s": group["wall s"].median(), "runs in the fuzzy basin (Ku > 0.5)":
                    int((group.ku > 0.5).sum())})
        rows.append(row)
    return pd.DataFrame(rows)


def star_line(star: pd.Series) -> str:
    """Where J* lies: its value, optimizer, seed, budget and parameters."""
    return (f"J* = {star['best J']:.6f} ({star.optimizer}, seed {star.seed}, budget {star.budget}) at "
            + ", ".join(f"{name} = {star[name]:.4g}" for name in PARAMETER_NAMES))


def groups_of(study: pd.DataFrame) -> list[tuple[str, pd.DataFrame]]:
    """The study split by experiment (problem) and budget, each with its label."""
    ambiguous = study.groupby("experiment").problem.nunique().gt(1).to_dict()
    return [(group_label(experiment, budget, problem, ambiguous[experiment]), group)
            for (experiment, problem, budget), group in study.groupby(["experiment", "problem", "budget"], sort=False)]


def problems_of(study: pd.DataFrame) -> list[tuple[str, pd.DataFrame]]:
    """The study split by experiment (problem), every budget together."""
    ambiguous = study.groupby("experiment").problem.nunique().gt(1).to_dict()
    return [(f"{experiment}{f' [{problem}]' if ambiguous[experiment] else ''}", group)
            for (experiment, problem), group in study.groupby(["experiment", "problem"], sort=False)]


def across_budgets(study: pd.DataFrame) -> list[str]:
    """Markdown: per experiment run at several budgets, each optimizer's hits at each budget (the run-length view)."""
    lines = []
    for label, group in problems_of(study):
        budgets = sorted(int(budget) for budget in group.budget.unique())
        if len(budgets) > 1:
            lines += [f"## {label}, across budgets", "",
                      "Runs within 0.1 % (within 1 %) of J* by each budget, of the seeds counted there. A seed's "
                      "run at a budget is its shortest run of at least that budget, read at that budget "
                      "(analysis/run_length.py).", "", markdown_table(budget_table(group, budgets)), ""]
    return lines


def report(groups, stars: dict, references: pd.DataFrame, study: pd.DataFrame) -> str:
    """report.md of the study: per experiment and budget, J* and what it was judged against, the summary."""
    lines = ["# Optimizers at equal budget", "",
             "Runs are compared within one experiment (the same problem) and one budget. A run reaches a target "
             "when its best feasible J so far is within that gap of J*.", ""]
    lines += across_budgets(study)
    for label, group in groups:
        judged = stars[group.problem.iloc[0]]
        lines += [f"## {label}", "", f"{star_line(judged['star'])}; J* is {judged['source']}.", ""]
        if judged["own"]:
            lines += ["**Warning: J* is not a reference here**, only the best these runs found.", ""]
        lines += [markdown_table(summary(group)), ""]
    if len(references):
        columns = ["experiment", "optimizer", "seed", "budget", "best J", "feasible", *PARAMETER_NAMES,
                   target_label(1e-3), "wall s"]
        lines += ["## Reference runs", "", markdown_table(references[columns]), ""]
    lines += ["![run length](run_length.png)", "", "![ECDF](ecdf.png)", "", "![best J](best_j.png)", "",
              "![basins](basins.png)", ""]
    return "\n".join(lines)


def optimizers(sweep_dir, reference_dirs=()) -> pd.DataFrame:
    """Write SWEEP_DIR/optimizers/ (WRITTEN: tables, report.md, figures); the study's table with its targets."""
    sweep_dir = Path(sweep_dir)
    study, curves = collect([sweep_dir])
    references, reference_curves = collect(reference_dirs) if reference_dirs else (study.iloc[:0], {})
    stars = judge(study, references)
    study = pd.concat([with_targets(group, curves, stars[problem]["star"]["best J"])
                       for problem, group in study.groupby("problem", sort=False)]).sort_index()
    study["J*"] = [stars[problem]["star"]["best J"] for problem in study.problem]
    study["J* judged against"] = [stars[problem]["source"] for problem in study.problem]
    if len(references):
        references = pd.concat([with_targets(group, reference_curves, stars[problem]["star"]["best J"])
                                for problem, group in references.groupby("problem", sort=False)
                                if problem in stars]).sort_index()
    groups = groups_of(study)
    out = sweep_dir / "optimizers"
    study_file, reference_file, text_file, ecdf_file, best_file, basins_file, run_length_file = WRITTEN
    store.write_table(study, out / study_file)
    if len(references):
        store.write_table(references, out / reference_file)
    else:  # an earlier call's references would be taken for this one's
        (out / reference_file).unlink(missing_ok=True)
    save(ecdf_figure(groups), out / ecdf_file)
    save(best_figure(groups, [stars[group.problem.iloc[0]]["star"]["best J"] for _, group in groups]), out / best_file)
    save(basins_figure(groups), out / basins_file)
    save(run_length_figure(problems_of(study)), out / run_length_file)
    write_text(report(groups, stars, references, study), out / text_file)
    for judged in stars.values():
        if judged["own"]:
            print(f"analysis.optimizers: warning: experiment {judged['experiment']}: J* is only these runs' own best "
                  "(no --reference run)", file=sys.stderr)
    return study


def main(argv=None) -> None:
    """Command line entry point."""
    parser = argparse.ArgumentParser(prog="python -m analysis.optimizers", description=__doc__)
    parser.add_argument("sweep_dir", type=Path, help="a multirun over optimizer=... and seed=...")
    parser.add_argument("--reference", type=Path, nargs="*", default=[],
                        help="folders of long reference runs: they count for J*, not in the comparison")
    args = parser.parse_args(argv)
    study = report_errors("analysis.optimizers", lambda: optimizers(args.sweep_dir, args.reference))
    for label, group in groups_of(study):
        print(f"{label}: J* = {group['J*'].iloc[0]:.6f}, {group['J* judged against'].iloc[0]}\n"
              f"{markdown_table(summary(group))}")
    out = args.sweep_dir / "optimizers"
    written = [name for name in WRITTEN if (out / name).is_file()]
    print(f"written to {out}: {', '.join(written)}")


if __name__ == "__main__":
    main()
