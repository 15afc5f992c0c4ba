"""python -m analysis.box [OUT_DIR]: the search box decides the answer; eq. 7 tuned with de_cma in three boxes.

Each box is tuned from several seeds (wide boxes hold more basins) and its best run kept; the report gives
its J, parameters, metrics, feasibility and stability, how many seeds reached it, and the share of the
robustness envelope (625 cells of plant error and step) where it is feasible and stable.
"""

import argparse
import sys
from pathlib import Path

import numpy as np
import pandas as pd

from analysis.common import counter, markdown_table, simulating, write_text
from analysis.envelope import envelope_summary, envelope_table, nominal_j
from fpid import store
from fpid.names import PARAMETER_NAMES
from fpid.problem.problem import Problem
from fpid.settings.compose import compose
from fpid.tuning.loop import tune
from fpid.tuning.pool import WorkerPool

WIDE = {"kp0": [50.0, 2000.0], "ki0": [0.0, 10.0], "kd0": [5.0, 300.0], "ke": [0.1, 20.0], "kec": [0.01, 10.0],
        "ku": [0.0, 10.0]}
BOXES = {  # name -> bounds changed from the paper's box (conf/bounds/paper.yaml)
    "paper": {},
    "wide": WIDE,
    "wider": {**WIDE, "kp0": [50.0, 5000.0], "ku": [0.0, 40.0]},
}
REACHED = 1e-3  # a seed reached the box's best J when within this share of it
WRITTEN = ("box.parquet", "runs.parquet", "report.md")


def box_config(name: str, seed: int, budget: int, workers: int):
    """The paper experiment with de_cma at budget, the box's bounds and the seed."""
    bounds = [f"bounds.{key}=[{lo:g},{hi:g}]" for key, (lo, hi) in BOXES[name].items()]
    return compose("paper", ["optimizer=de_cma", f"optimizer.budget={budget}", f"seed={seed}", f"workers={workers}",
                             *bounds])


def tune_box(name: str, seeds, budget: int, workers: int) -> pd.DataFrame:
    """One row per seed: its best J, parameters and metrics (feasible, stable) in this box."""
    rows, seeds = [], list(seeds)
    label = f"box {name}: de_cma, {len(seeds)} seed{'s' if len(seeds) != 1 else ''} x {budget} evaluations"
    with counter(len(seeds) * budget, label, "eval") as bar:
        for index, seed in enumerate(seeds):
            problem = Problem(box_config(name, seed, budget, workers))
            with WorkerPool(problem, workers) as pool:
                result = tune(problem, evaluator=pool, on_batch=lambda evaluations, best, start=index * budget:
                              bar.update(start + evaluations - bar.n))
            metrics = problem.evaluate(result.best_theta).iloc[0]
            rows.append({"box": name, "seed": seed, "J": result.best_J,
                         **dict(zip(PARAMETER_NAMES, result.best_theta)),
                         **{key: metrics[key] for key in ("ITAE", "Ts", "OS", "Eu", "Sr", "stable", "feasible")},
                         "Eu / baseline": metrics.Eu / problem.baseline_metrics["Eu"]})
    return pd.DataFrame(rows)


def best_of(name: str, runs: pd.DataFrame, workers: int) -> dict:
    """The box's best run with how many seeds reached it and its envelope share (feasible and stable cells)."""
    best = runs.loc[runs.J.idxmin()]
    cfg = box_config(name, int(best.seed), 1, workers)
    params = pd.DataFrame([best[list(PARAMETER_NAMES)].to_numpy(dtype=float)], columns=list(PARAMETER_NAMES))
    params.insert(0, "controller", "pso_fuzzy_pid")
    envelope = envelope_summary(envelope_table(cfg, params, workers=workers, label=f"box {name}"),
                                nominal_j(cfg, params)).iloc[0]
    reached = int((runs.J <= best.J * (1 + REACHED)).sum())
    return {**best.to_dict(), "seeds reaching it": f"{reached} of {len(runs)}",
            "envelope: feasible and stable": envelope["feasible and stable"], "envelope: stable": envelope["stable"]}


def bounds_text(name: str) -> str:
    """The box in one line: its bounds that differ from the paper's, or 'the paper's'."""
    return "the paper's" if not BOXES[name] else ", ".join(f"{key} <= {hi:g}" for key, (_, hi) in BOXES[name].items())


def report(table: pd.DataFrame, budget: int, seeds: int) -> str:
    """report.md: the three boxes side by side, and what they say."""
    shown = table.assign(box=[f"{name} ({bounds_text(name)})" for name in table.box])
    columns = ["box", "J", *PARAMETER_NAMES, "ITAE", "Ts", "OS", "Eu / baseline", "Sr", "feasible", "stable",
               "envelope: feasible and stable", "seeds reaching it"]
    falling = bool(np.all(np.diff(table.J.to_numpy()) < 0))
    return "\n".join([
        "# The box decides the answer", "",
        f"eq. 7 tuned with de_cma ({budget} evaluations, {seeds} seeds a box; the best run kept) in the paper's box "
        "and two wider ones. The envelope share is of the 625 cells of gain, den_s3 and den_s2 deviations of "
        "-30 to +30 % and steps of 0.5 to 10 m where the tuned controller is feasible and stable. A seed reached the "
        f"box's best J when within {REACHED * 100:g} % of it.", "",
        markdown_table(shown[columns]), "",
        ("J falls as the box widens: the bounds, not eq. 7, pick the answer." if falling else
         "J does not fall with every widening here; see the seeds column (wide boxes hold more basins)."), ""])


def box_study(out_dir: Path, budget: int = 15300, seeds: int = 8, workers: int = 2) -> pd.DataFrame:
    """Tune every box, write OUT_DIR/{box.parquet, runs.parquet, report.md}; the boxes' table back."""
    runs = pd.concat([tune_box(name, range(seeds), budget, workers) for name in BOXES], ignore_index=True)
    table = pd.DataFrame([best_of(name, runs[runs.box == name], workers) for name in BOXES])
    store.write_table(table, out_dir / WRITTEN[0])
    store.write_table(runs, out_dir / WRITTEN[1])
    write_text(report(table, budget, seeds), out_dir / WRITTEN[2])
    return table


def main(argv=None) -> None:
    """Command line entry point."""
    parser = argparse.ArgumentParser(prog="python -m analysis.box", description=__doc__)
    parser.add_argument("out_dir", type=Path, nargs="?", default=Path("runs/box"),
                        help="where box.parquet, runs.parquet and report.md go (default runs/box)")
    parser.add_argument("--budget", type=int, default=15300, help="de_cma evaluations per seed (default 15300)")
    parser.add_argument("--seeds", type=int, default=8, help="seeds per box, 0..N-1 (default 8)")
    parser.add_argument("--workers", type=int, default=2, help="processes evaluating (default 2)")
    args = parser.parse_args(argv)
    table = simulating("analysis.box", lambda: box_study(args.out_dir, args.budget, args.seeds, args.workers))
    for _, row in table.iterrows():
        print(f"{row.box}: J {row.J:.6f}, kp0 {row.kp0:.4g}, ku {row.ku:.4g}, feasible {bool(row.feasible)}, "
              f"envelope {row['envelope: feasible and stable']:.1%}", file=sys.stderr)
    print(f"written to {args.out_dir}: {', '.join(WRITTEN)}")


if __name__ == "__main__":
    main()
