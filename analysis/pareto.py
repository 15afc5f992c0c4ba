"""python -m analysis.pareto RUN_DIR [--pick METRIC=VALUE] | SWEEP_DIR: pick from a front, or compare seeds' fronts."""

import argparse
import sys
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np
import pandas as pd
import yaml
from omegaconf import OmegaConf

from analysis.common import markdown_table, report_errors, run_config, write_text
from fpid import store
from fpid.names import METRIC_NAMES, PARAMETER_NAMES
from fpid.problem.pareto import nondominated
from fpid.store.figures import UNITS, save

PICKED = "picked"  # RUN_DIR/picked/experiment/picked.yaml: an experiment fpid.run accepts
RUN_SECTIONS = ("plant", "controller", "sim", "fitness", "bounds")  # what a picked design carries from its run


def parse_pick(text: str) -> tuple[str, float]:
    """METRIC=VALUE -> (metric, value); ValueError naming --pick."""
    metric, _, value = text.partition("=")
    if metric not in METRIC_NAMES:
        raise ValueError(f"--pick: {metric!r} is not one of {', '.join(METRIC_NAMES)} (write METRIC=VALUE)")
    try:
        return metric, float(value)
    except ValueError:
        raise ValueError(f"--pick: {value!r} is not a number (write METRIC=VALUE, e.g. Eu=7980)") from None


def front_of(run_dir: Path, example: str) -> pd.DataFrame:
    """A run's pareto.parquet; a sweep folder is named as one, with how to pick from one of its runs."""
    path = Path(run_dir) / "pareto.parquet"
    if not path.is_file():
        runs = sorted(found.parent for found in Path(run_dir).rglob("pareto.parquet"))
        if runs:
            raise ValueError(f"{run_dir}: a sweep folder of {len(runs)} Pareto runs, not one run; pick from one "
                             f"seed's front, e.g. python -m analysis.pareto {runs[0]} --pick {example}")
    return store.read_table(path)


def pick(run_dir: Path, metric: str, value: float, force: bool = False) -> tuple[pd.Series, Path, str | None]:
    """The front point nearest value in metric (ties: the lowest ITAE), written as an experiment file that evaluates it.

    The file keeps the run's plant, controller (the baseline J is normalised by), simulation, fitness and bounds, and
    gives the point as `given` with optimizer.budget = 0. Also back: why the pick is an end of the front, if it is.
    ValueError when an earlier pick's file exists and not force.
    """
    run_dir = Path(run_dir)
    front = front_of(run_dir, f"{metric}={value:g}")
    if front.empty:
        raise ValueError(f"{run_dir / 'pareto.parquet'}: the front is empty")
    path = run_dir / PICKED / "experiment" / f"{PICKED}.yaml"
    if path.is_file() and not force:
        raise ValueError(f"{path}: an earlier pick is there; give --force to replace it (or copy it away first)")
    low, high = float(front[metric].min()), float(front[metric].max())
    distance = (front[metric] - value).abs()
    chosen = front.loc[front.assign(distance=distance).sort_values(["distance", "ITAE"]).index[0]]
    outside = None if low <= value <= high else (
        f"{metric} = {value:g} is outside the front ({metric} {low:.5g} to {high:.5g}): picked its nearest end, "
        f"{metric} = {chosen[metric]:.5g}")
    settings = OmegaConf.to_container(run_config(run_dir), resolve=True)
    picked = {key: settings[key] for key in RUN_SECTIONS if key in settings}
    picked["optimizer"] = {"budget": 0}
    picked["given"] = {**{name: float(chosen[name]) for name in PARAMETER_NAMES},
                       "source": str(run_dir / "pareto.parquet"),
                       "recorded": {name: float(chosen[name]) for name in (*METRIC_NAMES, "J")}}
    picked["experiment_name"] = PICKED
    header = (f"# @package _global_\n# {metric} = {chosen[metric]:.6g}: the front point of {run_dir} nearest "
              f"{metric} = {value:g}, evaluated without tuning (optimizer.budget = 0) with that run's plant, "
              "controller, simulation, fitness and bounds\n")
    write_text(header + yaml.safe_dump(picked, sort_keys=False), path)
    return chosen, path, outside


def run_command(run_dir: Path) -> str:
    """The command that evaluates the picked design: its run's tuned row is the pick, beside what the front recorded."""
    return f"python -m fpid.run --config-dir {run_dir / PICKED} +experiment={PICKED}"


def seed_fronts(sweep_dir: Path) -> dict[str, pd.DataFrame]:
    """Each run's front below a sweep folder, keyed by its folder name."""
    runs = sorted(path.parent for path in Path(sweep_dir).rglob("pareto.parquet"))
    if not runs:
        raise ValueError(f"{sweep_dir}: no pareto.parquet below it (run a sweep of +experiment=pareto)")
    return {str(run.relative_to(sweep_dir)): store.read_table(run / "pareto.parquet") for run in runs}


def dominated_share(front: np.ndarray, reference: np.ndarray) -> float:
    """Share of reference points that some point of front weakly dominates (the front attains them)."""
    covered = np.array([np.any(np.all(front <= point, axis=1)) for point in reference])
    return float(covered.mean())


def compare_seeds(sweep_dir: Path) -> pd.DataFrame:
    """Per run: final hypervolume, front size, attainment of the union front, Eu span; written with a report."""
    fronts = seed_fronts(sweep_dir)
    objectives = None
    rows, finals = [], []
    for name, front in fronts.items():
        cfg = run_config(sweep_dir / name)
        objectives = list(cfg.optimizer.objectives)
        history = store.read_table(sweep_dir / name / "history.parquet")
        baseline = store.read_table(sweep_dir / name / "metrics.parquet").set_index("controller").loc["fuzzy_pid"]
        rows.append({"run": name, "seed": int(cfg.seed), "points": len(front),
                     "hypervolume": float(history.hypervolume.iloc[-1]),
                     "Eu low / baseline": front.Eu.min() / baseline.Eu,
                     "Eu high / baseline": front.Eu.max() / baseline.Eu,
                     "ITAE low": front.ITAE.min()})
        finals.append(front[objectives].to_numpy())
    union = np.vstack(finals)
    union = union[nondominated(union)]
    for row, points in zip(rows, finals):
        row["attains union front"] = dominated_share(points, union)
    table = pd.DataFrame(rows)
    out = Path(sweep_dir) / "pareto"
    store.write_table(table, out / "pareto_seeds.parquet")
    labels = {row["run"]: f"seed {row['seed']}" + (f" ({row['run']})" if row["run"] != str(row["seed"]) else "")
              for row in rows}
    save(fronts_figure(fronts, objectives, labels), out / "fronts.png")
    mean, std = table.hypervolume.mean(), table.hypervolume.std(ddof=1) if len(table) > 1 else 0.0
    text = ["# Pareto fronts across seeds", "",
            f"Hypervolume (objectives {', '.join(objectives)} / the baseline fuzzy PID, reference 1.5 each): "
            f"{mean:.4f} ± {std:.4f} (std / mean {std / mean * 100:.2f} %, {len(table)} runs). 'attains union "
            "front': the share of the points of all runs' joint front that this run's front reaches or beats.", "",
            markdown_table(table), "", "![fronts](fronts.png)", ""]
    write_text("\n".join(text), out / "report.md")
    return table


def fronts_figure(fronts: dict[str, pd.DataFrame], objectives, labels: dict[str, str]):
    """Every run's front in the first two objectives, each labelled by its seed."""
    figure, axis = plt.subplots(figsize=(7, 4.5))
    x, y = objectives[:2]
    for name, front in fronts.items():
        axis.plot(front[x], front[y], "o-", ms=2.5, lw=0.8, label=labels[name])
    axis.set(xlabel=UNITS[x], ylabel=UNITS[y], title="Feasible fronts, one per run")
    axis.grid(alpha=0.3)
    axis.legend(fontsize=7)
    return figure


def main(argv=None) -> None:
    """Command line entry point."""
    parser = argparse.ArgumentParser(prog="python -m analysis.pareto", description=__doc__)
    parser.add_argument("directory", type=Path, help="a +experiment=pareto run, or a sweep folder of them")
    parser.add_argument("--pick", help=f"METRIC=VALUE, METRIC one of {', '.join(METRIC_NAMES)} (e.g. Eu=7980): "
                                       "the nearest front point, written as an experiment file")
    parser.add_argument("--force", action="store_true", help="replace an earlier pick's experiment file")
    args = parser.parse_args(argv)
    if args.pick:
        metric, value = report_errors("analysis.pareto", lambda: parse_pick(args.pick))
        chosen, path, outside = report_errors("analysis.pareto",
                                              lambda: pick(args.directory, metric, value, args.force))
        if outside:
            print(f"analysis.pareto: note: {outside}", file=sys.stderr)
        columns = [*PARAMETER_NAMES, *METRIC_NAMES, "J"]
        print(markdown_table(chosen[columns].to_frame().T))
        print(f"written to {path}; evaluate it (no tuning) with\n  {run_command(args.directory)}", file=sys.stderr)
        return
    table = report_errors("analysis.pareto", lambda: compare_seeds(args.directory))
    print(markdown_table(table))
    print(f"written to {args.directory / 'pareto'} (pareto_seeds.parquet, report.md, fronts.png)")


if __name__ == "__main__":
    main()
