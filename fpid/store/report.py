"""The console comparison table: our controllers beside the paper's rows, when the run's condition is the paper's."""

import math

import pandas as pd

from fpid.names import METRIC_COLUMNS, METRIC_NAMES, PARAMETER_NAMES
from fpid.paper import PAPER, PAPER_FIGURE_TEXT, PAPER_STEP, PAPER_STEP_TIME
from fpid.settings.settings import Settings

PAPER_RUN = "a 1 m step at t = 1 s on the nominal plant, unshaped, with no disturbance or noise"


def paper_condition(settings: Settings) -> str | None:
    """None when the run's condition is the paper's (1 m step at t = 1 s, nominal plant, no disturbance), else why."""
    sim = settings.sim
    if sim.staircase:
        return "a staircase command"
    if sim.step != PAPER_STEP or sim.step_time != PAPER_STEP_TIME:
        return f"a {sim.step:g} m step at t = {sim.step_time:g} s"
    if any(value for value in settings.plant.deviation.values()):
        return "a deviated plant"
    if sim.disturbance_amplitude or sim.noise_std:
        return "a disturbance or sensor noise"
    controller = settings.controller
    if controller.command_rate is not None or controller.prefilter is not None:
        return "a shaped command (controller.command_rate or controller.prefilter)"
    if controller.anti_windup != "conditional":
        return f"{controller.anti_windup} anti-windup"
    return None


def ratios(metrics: pd.DataFrame) -> dict[str, float]:
    """Tuned / baseline fuzzy PID for each metric (Sr as a difference)."""
    rows = metrics.set_index("controller")
    base, tuned = rows.loc["fuzzy_pid"], rows.loc["pso_fuzzy_pid"]
    out = {name: float(tuned[name] / base[name]) if base[name] else float("nan") for name in METRIC_COLUMNS[:4]}
    out["Sr"] = float(tuned["Sr"] - base["Sr"])
    return out


def _cell(value, width: int = 12, form: str = ".4g") -> str:
    """A right-aligned number, or '-' where there is none (never 'nan')."""
    if value is None or (isinstance(value, float) and not math.isfinite(value)):
        return f"{'-':>{width}s}"
    return f"{value:{width}{form}}"


def _difference(ours: float, paper: float | None, name: str) -> str:
    """Ours against the paper: relative for ITAE, Ts, OS, Eu; a difference for Sr."""
    if paper is None or not (math.isfinite(ours) and math.isfinite(paper)) or (name != "Sr" and paper == 0):
        return f"{'-':>12s}"
    if name == "Sr":
        return f"{ours - paper:+12.4f}"
    return f"{(ours / paper - 1) * 100:+11.1f}%"


def comparison_table(metrics: pd.DataFrame, params: pd.DataFrame | None = None, condition: str | None = None,
                     names: dict[str, str] | None = None, beside: dict | None = None) -> str:
    """Our controllers, each with the paper's rows and our difference; the paper's rows only if comparable.

    names: a row label for a controller key (the tuned row of another optimizer than PSO is not 'pso_fuzzy_pid').
    beside: controller key -> (label, values) shown beside it instead of the paper's rows, or None for no rows
    (a given controller is compared with the run it came from, not with the paper's tuned row).
    """
    rows = metrics.set_index("controller")
    names, beside = names or {}, beside or {}
    word = "given" if "pso_fuzzy_pid" in beside else "tuned"
    lines = [f"{'':26s}" + "".join(f"{name:>12s}" for name in METRIC_NAMES)]

    def line(label, values):
        return f"{label:26s}" + "".join(_cell(values.get(name)) for name in METRIC_NAMES)

    for controller in rows.index:
        ours = rows.loc[controller]
        lines.append(line(names.get(controller, controller), ours.to_dict()))
        if controller in beside:
            if beside[controller] is not None:
                label, values = beside[controller]
                lines.append(f"  {label}")
                lines.append(line("  recorded there", values))
                lines.append(f"{'  this run vs recorded':26s}" + "".join(_difference(ours[n], values.get(n), n)
                                                                        for n in METRIC_COLUMNS))
            continue
        if condition is not None:
            continue
        table, text = PAPER.get(controller), PAPER_FIGURE_TEXT.get(controller)
        if table is None:
            lines.append(f"{'  paper':26s}(reports no values for this controller)")
            continue
        lines.append(line("  paper table", table))
        lines.append(f"{'  ours vs paper table':26s}" + "".join(_difference(ours[n], table.get(n), n)
                                                               for n in METRIC_COLUMNS))
        lines.append(line("  paper figure text", text))
        lines.append(f"{'  ours vs figure text':26s}" + "".join(_difference(ours[n], text.get(n), n)
                                                               for n in METRIC_COLUMNS))
    ours = ratios(metrics)

    def change(values):
        cells = [_difference(values[name], 1.0, name) for name in METRIC_COLUMNS[:4]]
        return "".join(cells) + _difference(values["Sr"], 0.0, "Sr")

    lines.append(f"{f'change ours ({word}/base)':26s}" + change(ours))
    if condition is None and word == "tuned":
        paper = ratios(pd.DataFrame([{"controller": name, **values} for name, values in PAPER.items()]))
        lines.append(f"{'change paper':26s}" + change(paper))
    elif condition is not None:
        lines.append(f"paper's values not shown: this run has {condition}; the paper's is {PAPER_RUN}")
    feasible = bool(rows.loc["pso_fuzzy_pid", "feasible"])
    lines.append(f"{word} fuzzy PID feasible (energy, saturation and stability constraints): {feasible}")
    if "stable" in rows and not rows.stable.all():
        lines.append("not stable (unsettled at the end, or still oscillating over the last fifth): "
                     + ", ".join(rows.index[~rows.stable.astype(bool)]))
    if params is not None:
        tuned = params.set_index("controller").loc["pso_fuzzy_pid"]
        lines.append(f"{word} parameters: " + ", ".join(f"{name} = {tuned[name]:.4g}" for name in PARAMETER_NAMES))
    return "\n".join(lines)
