"""python -m analysis.open_choices [OUT_DIR]: re-tune under alternatives to each choice the paper leaves open."""

import argparse
import sys
from pathlib import Path

import pandas as pd

from analysis.common import markdown_table, simulating, write_text
from fpid import store
from fpid.names import KP0, KU
from fpid.problem.problem import Problem
from fpid.settings.compose import compose
from fpid.tuning.loop import tune

CHOICES = {  # choice -> alternatives to the paper experiment's value (conf/experiment/paper.yaml)
    "fitness.saturation_tolerance": ["0.002", "null"],
    "controller.u_max": ["200", "250"],
    "sim.dt": ["0.0005", "0.002"],
    "controller.derivative_filter": ["0.008", "0.016"],
    "controller.derivative_kick": ["false"],
    "controller.kec": ["0.35", "1.35"],
    "output scales": ["x0.5", "x2"],
    "bounds.kp0": ["[50,450]", "[50,1000]"],
    "optimizer.constraints": ["feasibility_first"],
    "optimizer.topology": ["von_neumann"],
}
DEFAULTS = "paper experiment"
SCALE_KEYS = ("kp", "ki", "kd")


def overrides_for(cfg, choice: str, value: str) -> list[str]:
    """Hydra overrides for one alternative (none for the paper experiment's own values)."""
    if value == DEFAULTS:
        return []
    if choice == "output scales":
        factor = float(value[1:])
        return [f"controller.output_scales.{key}={cfg.controller.output_scales[key] * factor}" for key in SCALE_KEYS]
    return [f"{choice}={value}"]


def constraints_label(cfg) -> str:
    """Which constraints a row's feasibility is judged under."""
    return "energy only" if cfg.fitness.saturation_tolerance is None else "energy and saturation"


def evaluate_choice(choice: str, value: str, seed: int) -> dict:
    """Baseline and tuned metrics under one alternative, as one row."""
    cfg = compose("paper", overrides_for(compose("paper"), choice, value) + [f"seed={seed}", "workers=1"])
    problem = Problem(cfg)
    result = tune(problem)
    base = problem.baseline_metrics
    tuned = problem.evaluate(result.best_theta).iloc[0]
    return {"choice": choice, "value": value, "base OS": base["OS"], "base Eu": base["Eu"], "base Sr": base["Sr"],
            "ITAE ratio": tuned.ITAE / base["ITAE"], "Ts ratio": tuned.Ts / base["Ts"],
            "OS ratio": tuned.OS / base["OS"], "Eu ratio": tuned.Eu / base["Eu"], "Sr change": tuned.Sr - base["Sr"],
            "tuned kp0": result.best_theta[KP0], "tuned ku": result.best_theta[KU], "J": result.best_J,
            "feasible": bool(tuned.feasible), "feasible under": constraints_label(cfg)}


def evaluate_all(seed: int) -> pd.DataFrame:
    """One row per alternative of every choice."""
    rows = [evaluate_choice("defaults", DEFAULTS, seed)]
    for choice, values in CHOICES.items():
        for value in values:
            rows.append(evaluate_choice(choice, value, seed))
            print(f"{choice} = {value}: done", file=sys.stderr)
    return pd.DataFrame(rows)


def main(argv=None) -> None:
    """Run every alternative (seed 0 by default) and write open_choices.parquet and report.md."""
    parser = argparse.ArgumentParser(prog="python -m analysis.open_choices", description=__doc__)
    parser.add_argument("out_dir", type=Path, nargs="?", default=Path("runs/open_choices"),
                        help="where open_choices.parquet and report.md go (default runs/open_choices)")
    parser.add_argument("--seed", type=int, default=0, help="seed of every re-tuning (default 0)")
    args = parser.parse_args(argv)
    table = simulating("analysis.open_choices", lambda: evaluate_all(args.seed))
    store.write_table(table, args.out_dir / "open_choices.parquet")
    text = ["# How much the paper's open choices matter", "",
            f"Each row re-evaluates the baseline fuzzy PID and re-tunes (seed {args.seed}) with one setting of the "
            "paper experiment changed; the first row is the paper experiment itself. Ratios are tuned / baseline "
            "under that row's setting; 'feasible under' names the constraints the row is judged by.", "",
            markdown_table(table), ""]
    write_text("\n".join(text), args.out_dir / "report.md")
    print(markdown_table(table))


if __name__ == "__main__":
    main()
