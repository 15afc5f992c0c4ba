"""python -m analysis.open_choices [OUT_DIR]: re-tune under alternatives to each choice the paper leaves open."""

import argparse
import sys
from pathlib import Path

import pandas as pd

from analysis.common import markdown_table, report_errors, write_text
from fpid import store
from fpid.hydra_compose import compose
from fpid.problem import Problem
from fpid.tuning import tune

CHOICES = {  # choice -> alternatives (the first of each is our default)
    "fitness.saturation_tolerance": ["0.001", "0.002", "null"],
    "controller.u_max": ["200", "150", "300"],
    "sim.dt": ["0.001", "0.0005", "0.002"],
    "controller.derivative_filter": ["0.01", "0.005", "0.02"],
    "controller.derivative_kick": ["false", "true"],
    "controller.kec": ["0.45", "0.15", "1.5"],
    "output scales": ["x1", "x5"],
    "pso.selection": ["penalty", "feasibility_first"],
}
SCALED = ["controller.output_scales.kp=50", "controller.output_scales.ki=0.5", "controller.output_scales.kd=10"]


def overrides_for(choice: str, value: str) -> list[str]:
    """Hydra overrides for one alternative."""
    if choice == "output scales":
        return SCALED if value == "x5" else []
    return [f"{choice}={value}"]


def evaluate_choice(choice: str, value: str, seed: int) -> dict:
    """Baseline and tuned metrics under one alternative, as one row."""
    cfg = compose("paper", overrides_for(choice, value) + [f"seed={seed}", "workers=1"])
    problem = Problem(cfg)
    result = tune(cfg, problem=problem)
    base = problem.baseline_metrics
    tuned = problem.evaluate(result.best_theta).iloc[0]
    return {"choice": choice, "value": value, "base OS": base["OS"], "base Eu": base["Eu"], "base Sr": base["Sr"],
            "ITAE ratio": tuned.ITAE / base["ITAE"], "Ts ratio": tuned.Ts / base["Ts"],
            "OS ratio": tuned.OS / base["OS"], "Eu ratio": tuned.Eu / base["Eu"], "Sr change": tuned.Sr - base["Sr"],
            "tuned kp0": result.best_theta[0], "tuned ku": result.best_theta[5], "J": result.best_J,
            "feasible": bool(tuned.feasible)}


def evaluate_all(seed: int) -> pd.DataFrame:
    """One row per alternative of every choice."""
    rows = []
    for choice, values in CHOICES.items():
        for value in values:
            rows.append(evaluate_choice(choice, value, seed))
            print(f"{choice} = {value}: done", file=sys.stderr)
    return pd.DataFrame(rows)


def main(argv=None) -> None:
    """Run every alternative (seed 0 by default) and write open_choices.parquet and report.md."""
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("out_dir", type=Path, nargs="?", default=Path("runs/open_choices"))
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args(argv)
    table = report_errors("analysis.open_choices", lambda: evaluate_all(args.seed))
    store.write_table(table, args.out_dir / "open_choices.parquet")
    text = ["# How much the paper's open choices matter", "",
            f"Each row re-calibrates the baseline fuzzy PID and re-tunes (seed {args.seed}) with one setting "
            "changed; the first row of each choice is our default.", "", markdown_table(table), ""]
    write_text("\n".join(text), args.out_dir / "report.md")
    print(markdown_table(table))


if __name__ == "__main__":
    main()
