"""python -m analysis.calibrate [OUT_DIR]: fit the paper's open choices to its table (baseline row, then tuned)."""

import argparse
import sys
from dataclasses import replace
from pathlib import Path

import numpy as np
import pandas as pd

from analysis.common import markdown_table, simulating, write_text
from fpid import store
from fpid.names import KU, METRIC_COLUMNS
from fpid.paper import PAPER
from fpid.problem.problem import Problem
from fpid.settings.compose import compose
from fpid.settings.settings import Settings
from fpid.tuning.loop import tune
from fpid.tuning.pool import WorkerPool

TARGET = PAPER["fuzzy_pid"]
RELATIVE = ("ITAE", "Ts", "OS", "Eu")  # residual (ours - paper) / paper
SATURATION_DIGIT = 0.001  # the paper prints Sr = 0.004 to one digit
SATURATION_FREE = 0.0004  # |Sr - 0.004| up to this costs nothing: strictly inside the printed digit
TOLERANCE = 0.05  # the targets: each relative residual within 5 %, Sr within the printed digit
CHOICES = {  # open choice -> search range; ku stays 1 (it only multiplies the output scales)
    "u_max": (150.0, 400.0),
    "output_scales.kp": (0.0, 40.0),
    "output_scales.ki": (0.0, 0.5),
    "output_scales.kd": (0.0, 10.0),
    "ke": (0.5, 10.0),
    "kec": (0.05, 3.0),
    "derivative_filter": (0.001, 0.05),
}
TUNED = PAPER["pso_fuzzy_pid"]
TUNED_OVERSHOOT_LIMIT = 0.02  # the tuned-row target: OS at most 0.02
FINALIST_BINS = 6
KICKS = (False, True)  # derivative_kick is fitted by running the search once for each value
PROFILE_POINTS = 41
WRITTEN = ("calibration.parquet", "finalists.parquet", "report.md")  # into OUT_DIR


def candidate_settings(base: Settings, values: np.ndarray, kick: bool) -> Settings:
    """base with the controller's open choices set to values (ordered as CHOICES) and the kick."""
    choice = dict(zip(CHOICES, values))
    c = base.controller
    baseline = c.baseline.copy()
    baseline[3], baseline[4] = choice["ke"], choice["kec"]
    scales = np.array([choice["output_scales.kp"], choice["output_scales.ki"], choice["output_scales.kd"]])
    controller = replace(c, baseline=baseline, output_scales=scales, u_max=choice["u_max"],
                         derivative_filter=choice["derivative_filter"], derivative_kick=kick)
    return replace(base, controller=controller)


def residuals(metrics: dict) -> dict:
    """Relative residuals on ITAE, Ts, OS, Eu; Sr's distance beyond 0.004 ± 0.0004, in units of 0.001."""
    out = {f"r_{name}": (metrics[name] - TARGET[name]) / TARGET[name] for name in RELATIVE}
    out["r_Sr"] = max(0.0, abs(metrics["Sr"] - TARGET["Sr"]) - SATURATION_FREE) / SATURATION_DIGIT
    return out


def objective_value(row: dict) -> float:
    """Sum of squared residuals (least squares on the paper's row)."""
    return float(sum(row[f"r_{name}"] ** 2 for name in (*RELATIVE, "Sr")))


class Calibration:
    """Evaluates candidates of the baseline fuzzy PID and records every one."""

    def __init__(self, base: Settings):
        self.base = base
        self.rows: list[dict] = []

    def evaluate(self, values: np.ndarray, kick: bool, stage: str) -> float:
        """Objective of one candidate; its values, metrics and residuals appended to rows."""
        row = {"stage": stage, "derivative_kick": kick, **dict(zip(CHOICES, map(float, values)))}
        try:
            metrics = Problem(candidate_settings(self.base, values, kick)).baseline_metrics
        except ValueError:  # the baseline diverges with these choices
            metrics = {name: np.nan for name in METRIC_COLUMNS}
            row.update(metrics, **{f"r_{name}": np.inf for name in (*RELATIVE, "Sr")}, objective=np.inf)
        else:
            row.update({name: float(value) for name, value in metrics.items()}, **residuals(metrics))
            row["objective"] = objective_value(row)
        self.rows.append(row)
        return row["objective"] if np.isfinite(row["objective"]) else 1e9

    def table(self) -> pd.DataFrame:
        """Every evaluated candidate."""
        frame = pd.DataFrame(self.rows)
        frame["within_targets"] = within_targets(frame)
        return frame


def within_targets(frame: pd.DataFrame) -> pd.Series:
    """Rows whose relative residuals are all within 5 % and whose Sr rounds to the paper's."""
    relative = np.all([frame[f"r_{name}"].abs() <= TOLERANCE for name in RELATIVE], axis=0)
    return pd.Series(relative & (frame["r_Sr"] == 0.0), index=frame.index)


def stage_bar(total: int, name: str, unit: str):
    """A tqdm bar on stderr for one stage of the calibration."""
    from tqdm import tqdm

    return tqdm(total=total, desc=name, unit=unit, file=sys.stderr, dynamic_ncols=True)


def search(calibration: Calibration, seed: int, generations: int, population: int) -> None:
    """scipy's differential evolution over CHOICES, once per derivative_kick value, seeded; a bar over generations."""
    from scipy.optimize import differential_evolution

    bounds = list(CHOICES.values())
    with stage_bar(len(KICKS) * generations, "stage 1/3: baseline fit (DE)", "generation") as bar:

        def generation_done(*_) -> None:
            bar.update()  # its True (the bar redrew) would stop scipy's search: return None

        for index, kick in enumerate(KICKS):
            differential_evolution(calibration.evaluate, bounds, args=(kick, "search"), seed=seed + index,
                                   maxiter=generations, popsize=population, polish=False, tol=0.0, init="sobol",
                                   callback=generation_done)
            bar.n = (index + 1) * generations  # a run that stopped early still fills its share
            bar.refresh()


def finalists(table: pd.DataFrame, bins: int) -> pd.DataFrame:
    """Per kick value, the best baseline fit in each of `bins` u_max quantile bins of the within-target set."""
    inside = table[within_targets(table) & (table.stage == "search")].copy()
    picks = []
    for _, group in inside.groupby("derivative_kick"):
        labels = pd.qcut(group.u_max, min(bins, len(group)), labels=False, duplicates="drop")
        picks.append(group.loc[group.groupby(labels).objective.idxmin()])
    return pd.concat(picks) if picks else inside


def tuned_residuals(metrics: pd.Series) -> dict:
    """Residuals of a tuned row: relative on ITAE and Ts; OS beyond 0.02 and infeasibility as large ones."""
    out = {f"tuned_r_{name}": (metrics[name] - TUNED[name]) / TUNED[name] for name in ("ITAE", "Ts")}
    out["tuned_r_OS"] = max(0.0, metrics.OS - TUNED_OVERSHOOT_LIMIT) / TUNED_OVERSHOOT_LIMIT
    out["tuned_r_feasible"] = 0.0 if metrics.feasible else 1.0
    return out


def tuned_row(base: Settings, values: np.ndarray, kick: bool, seed: int, workers: int) -> dict:
    """A candidate's tuned row: base's optimizer (de_cma, the reliable one) on its problem; metrics, residuals."""
    problem = Problem(replace(candidate_settings(base, values, kick), seed=seed))
    with WorkerPool(problem, workers) as pool:
        result = tune(problem, evaluator=pool)
    tuned = problem.evaluate(result.best_theta).iloc[0]
    row = {**{f"tuned_{name}": float(tuned[name]) for name in (*METRIC_COLUMNS, "J")},
           "tuned_feasible": bool(tuned.feasible), "tuned_ku": float(result.best_theta[KU]), **tuned_residuals(tuned)}
    row["tuned_objective"] = float(sum(row[f"tuned_r_{name}"] ** 2 for name in ("ITAE", "Ts", "OS", "feasible")))
    return row


def tune_finalists(base: Settings, picks: pd.DataFrame, seed: int, workers: int) -> pd.DataFrame:
    """Tune the baseline of each finalist with base's optimizer (seed); tuned metrics and residuals."""
    rows = []
    bar = stage_bar(len(picks), f"stage 2/3: tuning the finalists ({base.optimizer.name})", "finalist")
    for number, (_, pick) in enumerate(picks.iterrows()):
        values = pick[list(CHOICES)].to_numpy(dtype=float)
        row = {**pick.to_dict(), **tuned_row(base, values, bool(pick.derivative_kick), seed, workers)}
        row["total_objective"] = row["objective"] + row["tuned_objective"]
        rows.append(row)
        bar.write(f"finalist {number + 1}/{len(picks)}: u_max {pick.u_max:.4g}, kick {bool(pick.derivative_kick)}: "
                  f"tuned ITAE {row['tuned_ITAE']:.4g}, Ts {row['tuned_Ts']:.4g}", file=sys.stderr)
        bar.update()
    bar.close()
    return pd.DataFrame(rows)


def shipped(base: Settings, best: pd.Series, seed: int, workers: int) -> pd.Series:
    """The chosen values as conf/experiment/paper.yaml holds them (4 significant digits), re-evaluated: both rows."""
    values = np.array([float(f"{best[name]:.4g}") for name in CHOICES])
    kick = bool(best.derivative_kick)
    metrics = Problem(candidate_settings(base, values, kick)).baseline_metrics
    return pd.Series({**dict(zip(CHOICES, values)), "derivative_kick": kick,
                      **{name: float(metrics[name]) for name in METRIC_COLUMNS},
                      **tuned_row(base, values, kick, seed, workers)})


def profiles(calibration: Calibration, best: pd.Series) -> pd.DataFrame:
    """One choice at a time across its range, the others at the best: the interval around it where targets hold."""
    values = best[list(CHOICES)].to_numpy(dtype=float)
    rows = []
    bar = stage_bar(len(CHOICES), "stage 3/3: how flat the optimum is", "choice")
    for index, (name, (low, high)) in enumerate(CHOICES.items()):
        first = len(calibration.rows)
        grid = np.unique(np.append(np.linspace(low, high, PROFILE_POINTS), values[index]))
        for value in grid:
            moved = values.copy()
            moved[index] = value
            calibration.evaluate(moved, bool(best.derivative_kick), f"profile {name}")
        inside = within_targets(pd.DataFrame(calibration.rows[first:])).to_numpy()
        centre = int(np.searchsorted(grid, values[index]))
        left = right = centre
        while inside[centre] and left > 0 and inside[left - 1]:
            left -= 1
        while inside[centre] and right < len(grid) - 1 and inside[right + 1]:
            right += 1
        width = (grid[right] - grid[left]) / (high - low) if inside[centre] else 0.0
        rows.append({"choice": name, "best": values[index], "range searched": f"{low:g}..{high:g}",
                     "holds targets from": grid[left] if inside[centre] else np.nan,
                     "to": grid[right] if inside[centre] else np.nan, "share of range": width,
                     "verdict": "pinned" if width < 0.25 else ("loose" if width < 0.75 else "free")})
        bar.update()
    bar.close()
    return pd.DataFrame(rows)


def choice_block(best: pd.Series) -> list[str]:
    """The calibrated controller keys as YAML lines."""
    lines = ["controller:"] + [f"  {name}: {best[name]:.4g}" for name in CHOICES if "." not in name]
    lines.append(f"  derivative_kick: {str(bool(best.derivative_kick)).lower()}")
    lines += ["  output_scales:"] + [f"    {name.split('.')[1]}: {best[name]:.4g}" for name in CHOICES if "." in name]
    return lines


def rows_table(candidate: pd.Series) -> pd.DataFrame:
    """A candidate's baseline and tuned rows against the paper's, with the residuals."""
    def residual(ours, paper, name):
        return ours / paper - 1 if name != "Sr" else ours - paper

    return pd.DataFrame([{"metric": name, "paper": TARGET[name], "baseline": candidate[name],
                          "residual": residual(candidate[name], TARGET[name], name), "paper PSO": TUNED[name],
                          "tuned": candidate[f"tuned_{name}"],
                          "tuned residual": residual(candidate[f"tuned_{name}"], TUNED[name], name)}
                         for name in METRIC_COLUMNS])


def report(table: pd.DataFrame, finals: pd.DataFrame, best: pd.Series, profile: pd.DataFrame, seed: int,
           ships: pd.Series, optimizer) -> str:
    """report.md: what ships and its rows, the best candidate, the finalists, and how flat the optimum is."""
    searched = table[table.stage == "search"]
    per_kick = searched.loc[searched.groupby("derivative_kick").objective.idxmin()]
    final_columns = ["derivative_kick", "u_max", "objective", "ITAE", "Ts", "tuned_ITAE", "tuned_Ts", "tuned_OS",
                     "tuned_Eu", "tuned_Sr", "tuned_feasible", "tuned_ku", "total_objective"]
    lines = [
        "# Calibration of the open choices to the paper's table", "",
        f"`python -m analysis.calibrate` (seed {seed}) on the paper's clock: the 1 m step at t = 1 s, metrics from "
        "t = 0 (`sim.step_time=1`). Residuals are relative (ours / paper − 1) except Sr, a difference.", "",
        "**Stage 1: the baseline row.** scipy's differential evolution (Sobol start, no polish) over "
        f"{len(CHOICES)} choices, once with and once without the derivative kick: {len(searched)} candidates. "
        "Objective: least squares, the sum of squared relative residuals on ITAE, Ts, OS and Eu (the paper prints "
        "each to four digits, none is more trusted than another, and the square punishes the worst one most), "
        "plus Sr's distance beyond 0.004 ± 0.0004 in units of 0.001: Sr counts saturated samples and the paper "
        "prints it to one digit, so a relative error on it would chase the rounding.", "",
        f"**Stage 2: the tuned row.** The baseline row leaves most choices free (below), and "
        f"{int(within_targets(searched).sum())} of the searched candidates meet the baseline targets. Among them, "
        f"the best fit in each of {FINALIST_BINS} u_max bins per kick value ({len(finals)} finalists) is tuned with "
        f"{optimizer.name} ({optimizer.budget} evaluations, seed {seed}: the reliable optimizer, so the tuned row is "
        "eq. 7's optimum for that candidate, not one swarm's draw), and the one whose tuned ITAE and Ts are nearest "
        "the paper's (OS above 0.02 and infeasibility penalised) wins. This uses the paper's second row as data: "
        "the tuned row is fitted, not predicted.", "",
        "## Shipped", "",
        "The chosen values to four significant digits, as `conf/experiment/paper.yaml` holds them, and their rows "
        f"re-evaluated (the baseline fuzzy PID; the optimum found by {optimizer.name}):", "",
        "```", *choice_block(ships), "```", "", markdown_table(rows_table(ships)), "",
        f"Tuned Ku {ships.tuned_ku:.4g}, feasible {bool(ships.tuned_feasible)}, J {ships.tuned_J:.6f}.", "",
        "## Chosen, at full precision", "", markdown_table(rows_table(best)), "",
        f"Baseline objective {best.objective:.3g}, tuned objective {best.tuned_objective:.3g}.", "",
        "## Stage 1: best baseline fit with and without the derivative kick", "",
        markdown_table(per_kick[["derivative_kick", "objective", *METRIC_COLUMNS, *CHOICES]]), "",
        "## Stage 2: finalists", "", markdown_table(finals[final_columns]), "",
        "## How flat the optimum is", "",
        f"Each choice moved alone across its search range ({PROFILE_POINTS} points and the chosen value), the "
        "others at the chosen values: the interval around the choice where every baseline metric stays within the "
        "targets (relative residuals within 5 %, Sr within 0.004 ± 0.0004). *Pinned*: under a quarter of the "
        "range; *free*: over three quarters.", "", markdown_table(profile), "",
    ]
    return "\n".join(lines)


def calibrate(out_dir: Path, seed: int = 0, generations: int = 40, population: int = 10,
              bins: int = FINALIST_BINS, workers: int = 2, budget: int | None = None) -> pd.Series:
    """Search, tune finalists, profile; write calibration.parquet, finalists.parquet, report.md; what ships back.

    budget: the finalists' tuning evaluations (None: de_cma's default, at which it finds the optimum).
    """
    extra = [] if budget is None else [f"optimizer.budget={budget}"]
    base = Settings.parse(compose("paper", ["sim.step_time=1", "workers=1", "optimizer=de_cma", *extra]))
    calibration = Calibration(base)
    search(calibration, seed, generations, population)
    picks = finalists(calibration.table(), bins)
    if picks.empty:
        raise ValueError("calibration: no candidate meets the baseline targets; raise --generations")
    finals = tune_finalists(base, picks, seed, workers)
    best = finals.loc[finals.total_objective.idxmin()]
    profile = profiles(calibration, best)
    ships = shipped(base, best, seed, workers)
    table = calibration.table()
    table_file, finals_file, text_file = WRITTEN
    store.write_table(table, out_dir / table_file)
    store.write_table(finals, out_dir / finals_file)
    write_text(report(table, finals, best, profile, seed, ships, base.optimizer), out_dir / text_file)
    return ships


def main(argv=None) -> None:
    """Command line entry point."""
    parser = argparse.ArgumentParser(prog="python -m analysis.calibrate", description=__doc__)
    parser.add_argument("out_dir", type=Path, nargs="?", default=Path("runs/calibrate"),
                        help="where calibration.parquet and report.md go (default runs/calibrate)")
    parser.add_argument("--seed", type=int, default=0, help="seed of the differential evolution (default 0)")
    parser.add_argument("--generations", type=int, default=40, help="DE generations per kick value (default 40)")
    parser.add_argument("--population", type=int, default=10,
                        help="DE population per choice, scipy's popsize (default 10)")
    parser.add_argument("--bins", type=int, default=FINALIST_BINS,
                        help=f"u_max bins per kick value whose best fit is tuned (default {FINALIST_BINS})")
    parser.add_argument("--workers", type=int, default=2, help="processes for the finalists' tuning (default 2)")
    parser.add_argument("--budget", type=int, default=None,
                        help="the finalists' tuning evaluations (default: de_cma's, at which it finds the optimum)")
    args = parser.parse_args(argv)
    ships = simulating("analysis.calibrate", lambda: calibrate(args.out_dir, args.seed, args.generations,
                                                               args.population, args.bins, args.workers,
                                                               args.budget))
    print(f"shipped: {', '.join(f'{name} = {ships[name]:.4g}' for name in CHOICES)}, "
          f"derivative_kick = {bool(ships.derivative_kick)}; tuned ITAE {ships.tuned_ITAE:.4g}, "
          f"Ts {ships.tuned_Ts:.4g}", file=sys.stderr)
    print(f"calibration written to {args.out_dir}: {', '.join(WRITTEN)}")


if __name__ == "__main__":
    main()
