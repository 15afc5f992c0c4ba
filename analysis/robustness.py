"""python -m analysis.robustness RUN_DIR: the run's controllers, not re-tuned, over steps and model error."""

import argparse
import shutil
import sys
import tempfile
from pathlib import Path

import numpy as np
import pandas as pd

from analysis.common import (
    check_writable,
    markdown_table,
    progress,
    run_config,
    simulating,
    variant,
    write_text,
)
from analysis.envelope import (
    DEVIATIONS,
    STEPS,
    envelope_figure,
    envelope_section,
    envelope_summary,
    envelope_table,
    nominal_j,
    shown_summary,
)
from analysis.fuzzy_layer import effort_split, tuned_plain_pid
from analysis.robustness_figures import deviation_figure, step_figure
from fpid import store
from fpid.model.kernel import TAIL_SHARE
from fpid.model.plant import deviation_names
from fpid.names import KD0, KI0, KP0, KU, METRIC_COLUMNS, METRIC_NAMES, PARAMETER_NAMES
from fpid.problem.problem import Problem
from fpid.settings.compose import nominal_config
from fpid.settings.settings import Settings
from fpid.store.captions import controller_labels
from fpid.store.figures import save

COLUMNS = ["scenario", "controller", "step", "parameter", "deviation", *METRIC_NAMES, "stable", "J", "feasible",
           "settling_band"]
WRITTEN = ("robustness.parquet", "envelope.parquet", "envelope.png", "deviation.png", "step.png", "report.md")
BAND_MARGIN = 1.5  # the disturbance's settling band: this times the ripple the wave leaves on the baseline


def disturbance_band(cfg, params: pd.DataFrame) -> float:
    """A settling band (share of the step) a persistent disturbance allows: never below the run's own.

    BAND_MARGIN x the largest |e| the baseline fuzzy PID shows over the last fifth (the wave's and the noise's
    ripple, which no response escapes), divided by the step; the 2 % band would call every response unsettled.
    """
    problem = Problem(cfg)
    trace = problem.simulate(params.set_index("controller").loc["fuzzy_pid", list(PARAMETER_NAMES)].to_numpy(float))
    tail = trace.e.to_numpy()[len(trace) - 1 - int(TAIL_SHARE * (len(trace) - 1)):]
    step = abs(float(trace.r.iloc[-1])) or 1.0
    return max(problem.settings.fitness.settling_band, BAND_MARGIN * float(np.abs(tail).max()) / step)


def evaluate_condition(cfg, params: pd.DataFrame, labels: dict) -> list[dict]:
    """Rows for each controller of params under one condition (constraints against that condition's baseline)."""
    X = params[list(PARAMETER_NAMES)].to_numpy(dtype=float)
    try:
        scored = Problem(cfg).evaluate(X)
    except ValueError as error:
        print(f"analysis.robustness: {labels}: {error}", file=sys.stderr)
        scored = pd.DataFrame({name: np.nan for name in (*METRIC_NAMES, "J")}, index=range(len(X)))
        scored["feasible"] = False
        scored["stable"] = False
    rows = []
    for controller, (_, row) in zip(params.controller, scored.iterrows()):
        rows.append({**labels, "controller": controller, **{m: float(row[m]) for m in (*METRIC_NAMES, "J")},
                     "stable": bool(row["stable"]), "feasible": bool(row["feasible"])})
    return rows


def check_grid(cfg, steps, parameters, deviations) -> None:
    """ValueError naming the first bad argument: an unknown or ineffective parameter, a deviation not a fraction."""
    known = deviation_names(cfg.plant.den)
    for parameter in parameters:
        if parameter not in known:
            raise ValueError(f"--parameters: {parameter!r} is not one of {', '.join(known)} "
                             "(the coefficients of this plant that are non-zero)")
    for deviation in deviations:
        if not -1.0 < deviation < 1.0:
            raise ValueError(f"--deviations: {deviation:g} is not a fraction in (-1, 1); "
                             f"for {deviation:g} % give {deviation / 100:g}")
    for step in steps:
        if step == 0.0:
            raise ValueError("--steps: a step of 0 m has no response to measure")


def nominal_step(cfg) -> float:
    """The run's own step (m): the grid's nominal point."""
    return float(cfg.sim.step)


def robustness_table(cfg, params: pd.DataFrame, steps, parameters, deviations, disturbance: dict,
                     staircase: list) -> pd.DataFrame:
    """Every controller over step x parameter x deviation, plus disturbance and staircase scenarios."""
    rows = []
    grid = [(step, parameter, deviation) for step in steps for parameter in parameters for deviation in deviations]
    for step, parameter, deviation in progress(grid, "robustness: steps x plant deviations", "condition"):
        condition = variant(cfg, {"sim.step": float(step), "sim.staircase": [],
                                  f"plant.deviation.{parameter}": float(deviation)})
        rows += evaluate_condition(condition, params, {"scenario": "grid", "step": float(step),
                                                       "parameter": parameter, "deviation": float(deviation)})
    nominal = {"step": nominal_step(cfg), "parameter": "none", "deviation": 0.0}
    disturbed = variant(cfg, {f"sim.disturbance.{key}": value for key, value in disturbance.items()})
    band = disturbance_band(disturbed, params)
    rows += evaluate_condition(variant(disturbed, {"fitness.settling_band": band}), params,
                               {"scenario": "disturbance", **nominal, "settling_band": band})
    stairs = variant(cfg, {"sim.staircase": staircase, "sim.step_time": 0.0,
                           "sim.duration": max(float(cfg.sim.duration), staircase[-1][0] + 5.0)})
    rows += evaluate_condition(stairs, params, {"scenario": "staircase", **nominal, "step": float(staircase[-1][1])})
    table = pd.DataFrame(rows)
    table["settling_band"] = table.settling_band.fillna(float(cfg.fitness.settling_band))
    return table[COLUMNS]


def fuzzy_section(cfg, params: pd.DataFrame) -> str:
    """Markdown: effort split of the tuned controller and the tuned fuzzy PID against a tuned plain PID."""
    problem = Problem(cfg)
    rows = params.set_index("controller")
    tuned = rows.loc["pso_fuzzy_pid"].to_numpy(dtype=float)
    base = rows.loc["fuzzy_pid"].to_numpy(dtype=float)
    lines = ["## Does the fuzzy layer earn its place?", ""]
    ku_max = problem.bounds[5, 1]
    if tuned[KU] <= 1e-3 * max(ku_max, 1e-12):
        lines += [f"**The tuned Ku is {tuned[KU]:.3g}: the swarm switched the fuzzy layer off. The tuned "
                  "controller is a plain PID with retuned gains.**", ""]
    else:
        lines += [f"The tuned Ku is {tuned[KU]:.3g} (bounds 0..{ku_max:g}).", ""]
    split = effort_split(problem, tuned).rename(columns={"effort": "tuned effort", "share": "tuned share"})
    base_split = effort_split(problem, base)
    split["baseline effort"] = base_split.effort
    split["baseline share"] = base_split.share
    lines += ["Integral of |term| dt of each control term over the nominal run (base = K0 · signal, "
              "fuzzy = δK · Ku · s · signal):", "", markdown_table(split), ""]
    plain_theta, plain = tuned_plain_pid(cfg)
    fuzzy = problem.evaluate(tuned).iloc[0]
    compare = pd.DataFrame([
        {"controller": "PSO fuzzy PID (6 parameters)", **{m: float(fuzzy[m]) for m in (*METRIC_COLUMNS, "J")},
         "feasible": bool(fuzzy.feasible)},
        {"controller": "PSO plain PID (Kp0, Ki0, Kd0; Ku = 0)", **{m: float(plain[m]) for m in (*METRIC_COLUMNS, "J")},
         "feasible": bool(plain.feasible)},
    ])
    gain = (plain.J - fuzzy.J) / plain.J
    lines += ["Same swarm size, iterations, seed and constraints:", "", markdown_table(compare), "",
              f"Tuned plain PID: Kp0 = {plain_theta[KP0]:.4g}, Ki0 = {plain_theta[KI0]:.4g}, "
              f"Kd0 = {plain_theta[KD0]:.4g}. "
              f"The fuzzy PID's J is {abs(gain) * 100:.1f} % {'below' if gain > 0 else 'above'} the plain PID's.", ""]
    return "\n".join(lines)


def report(table: pd.DataFrame, run_metrics: pd.DataFrame, fuzzy: str, step: float, envelope: str = "") -> str:
    """report.md for one run's robustness."""
    nominal = table[(table.scenario == "grid") & (table.step == step) & (table.deviation == 0.0)]
    nominal = nominal.drop_duplicates("controller")
    lines = ["# Robustness of one run's controllers (not re-tuned)", "",
             "Feasible = within the energy and saturation constraints relative to the baseline fuzzy PID "
             "under the same condition, and stable. Stable = inside the settling band at the end and not leaving "
             "it with two or more sign changes of the error over the last fifth (1 = stable in the pivot tables).",
             "", f"## Nominal point (step {step:g} m, no deviation)", "",
             markdown_table(nominal[["controller", *METRIC_COLUMNS, "stable", "feasible"]]), "",
             "The run's own metrics:", "", markdown_table(run_metrics[["controller", *METRIC_COLUMNS]]), ""]
    grid = table[(table.scenario == "grid") & (table.step == step)]
    for parameter, group in grid.groupby("parameter", sort=False):
        wide = group.pivot_table(index="deviation", columns="controller", values=["ITAE", "OS", "stable"], sort=False)
        wide.columns = [f"{metric} {controller}" for metric, controller in wide.columns]
        lines += [f"## Plant {parameter} deviation (step {step:g} m)", "", markdown_table(wide.reset_index()), ""]
    steps = table[(table.scenario == "grid") & (table.deviation == 0.0)].drop_duplicates(["controller", "step"])
    wide = steps.pivot_table(index="step", columns="controller", values=["ITAE", "OS", "Sr", "stable"], sort=False)
    wide.columns = [f"{metric} {controller}" for metric, controller in wide.columns]
    lines += ["## Step size (no deviation)", "", markdown_table(wide.reset_index()), ""]
    for scenario in ("disturbance", "staircase"):
        rows = table[table.scenario == scenario]
        columns = ["controller", *METRIC_COLUMNS, "stable", "feasible"]
        lines += [f"## {scenario.capitalize()}", ""]
        if scenario == "disturbance":
            band = float(rows.settling_band.iloc[0])
            own = float(table.settling_band.iloc[0]) * 100
            lines += [f"Ts and stable here use a ±{band * 100:.3g} % settling band, not the run's ±{own:g} %: "
                      f"{BAND_MARGIN:g} × the largest error the baseline fuzzy PID leaves over the last fifth under "
                      "the persistent wave and noise, a ripple no response escapes (in the run's band none would "
                      "settle). Feasible uses the same band.", ""]
        lines += [markdown_table(rows[columns]), ""]
    lines += [envelope, fuzzy, "![deviation](deviation.png)", "", "![step](step.png)", ""]
    return "\n".join(lines)


def robustness(run_dir, steps=(0.5, 1.0, 2.0, 5.0), parameters=("gain", "den_s3", "den_s2"),
               deviations=(-0.3, -0.15, 0.0, 0.15, 0.3), disturbance=None, staircase=None,
               envelope_deviations=DEVIATIONS, envelope_steps=STEPS) -> pd.DataFrame:
    """Write RUN_DIR/robustness/{robustness.parquet, envelope.parquet, *.png, report.md}; the table back.

    The run's own step and a zero deviation are always in the grid (the nominal point); the folder is
    written whole or not at all.
    """
    run_dir = Path(run_dir)
    cfg = run_config(run_dir)
    check_writable(run_dir / "robustness", "analysis.robustness")
    check_grid(cfg, steps, parameters, deviations)
    check_grid(cfg, envelope_steps, (), envelope_deviations)
    params = store.read_table(run_dir / "params.parquet")
    run_metrics = store.read_table(run_dir / "metrics.parquet")
    disturbance = disturbance or {"amplitude": 20.0, "frequency": 0.5, "noise_std": 0.002}
    staircase = staircase or [[0.0, 1.0], [5.0, 2.0], [10.0, 3.0]]
    step = nominal_step(cfg)
    steps = sorted({float(value) for value in steps} | {step})
    deviations = sorted({float(value) for value in deviations} | {0.0})
    table = robustness_table(nominal_config(cfg), params, steps, parameters, deviations, disturbance, staircase)
    envelope = envelope_table(cfg, params, envelope_deviations, envelope_steps)
    summary = envelope_summary(envelope, nominal_j(cfg, params))
    print(markdown_table(shown_summary(summary)))
    text = report(table, run_metrics, fuzzy_section(cfg, params), step,
                  envelope_section(summary, envelope_deviations, envelope_steps))
    out = run_dir / "robustness"
    staging = Path(tempfile.mkdtemp(prefix=".robustness.", dir=run_dir))
    table_file, envelope_file, envelope_png, deviation_png, step_png, text_file = WRITTEN
    try:
        store.write_table(table, staging / table_file)
        store.write_table(envelope, staging / envelope_file)
        labels = controller_labels(Settings.parse(cfg))
        save(envelope_figure(envelope, labels), staging / envelope_png)
        save(deviation_figure(table, parameters, step, labels), staging / deviation_png)
        save(step_figure(table, labels), staging / step_png)
        write_text(text, staging / text_file)
        shutil.rmtree(out, ignore_errors=True)
        staging.rename(out)
    finally:
        shutil.rmtree(staging, ignore_errors=True)
    return table


def main(argv=None) -> None:
    """Command line entry point."""
    parser = argparse.ArgumentParser(prog="python -m analysis.robustness", description=__doc__)
    parser.add_argument("run_dir", type=Path, help="a run directory (holding .hydra/config.yaml and params.parquet)")
    parser.add_argument("--steps", type=float, nargs="+", default=[0.5, 1.0, 2.0, 5.0],
                        help="depth steps (m); the run's own step is always added (default 0.5 1 2 5)")
    parser.add_argument("--parameters", nargs="+", default=["gain", "den_s3", "den_s2"],
                        help="plant deviations: gain, and den_sK for each non-zero s^K denominator coefficient "
                             "below the leading one (the paper's plant: gain den_s3 den_s2)")
    parser.add_argument("--deviations", type=float, nargs="+", default=[-0.3, -0.15, 0.0, 0.15, 0.3],
                        help="fractions in (-1, 1), e.g. -0.3 for -30 %%; 0 is always added")
    parser.add_argument("--envelope-steps", type=float, nargs="+", default=list(STEPS),
                        help="steps (m) of the whole-envelope grid (default 0.5 1 2 5 10)")
    parser.add_argument("--envelope-deviations", type=float, nargs="+", default=list(DEVIATIONS),
                        help="fractions applied to gain, den_s3 and den_s2 together in the envelope grid "
                             "(default -0.3 -0.15 0 0.15 0.3: 125 plants)")
    parser.add_argument("--wave-amplitude", type=float, default=20.0, help="rudder-equivalent units")
    parser.add_argument("--wave-frequency", type=float, default=0.5, help="Hz")
    parser.add_argument("--noise-std", type=float, default=0.002, help="m")
    args = parser.parse_args(argv)
    disturbance = {"amplitude": args.wave_amplitude, "frequency": args.wave_frequency, "noise_std": args.noise_std}
    table = simulating("analysis.robustness", lambda: robustness(args.run_dir, args.steps, args.parameters,
                                                                 args.deviations, disturbance, None,
                                                                 args.envelope_deviations, args.envelope_steps))
    print(f"{len(table)} rows; written to {args.run_dir / 'robustness'}: {', '.join(WRITTEN)}")


if __name__ == "__main__":
    main()
