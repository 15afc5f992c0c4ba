"""The paper's reported figures and the console comparison table."""

import pandas as pd

from fpid.problem import METRIC_COLUMNS

PAPER = {  # paper table (abstract, section V): fuzzy PID -> PSO fuzzy PID
    "fuzzy_pid": {"ITAE": 0.2631, "Ts": 2.301, "OS": 0.1494, "Eu": 7980.0, "Sr": 0.004},
    "pso_fuzzy_pid": {"ITAE": 0.1473, "Ts": 1.613, "OS": 0.01839, "Eu": 7935.0, "Sr": 0.003},
}


def ratios(metrics: pd.DataFrame) -> dict[str, float]:
    """Tuned / baseline fuzzy PID for each metric (Sr as a difference)."""
    rows = metrics.set_index("controller")
    base, tuned = rows.loc["fuzzy_pid"], rows.loc["pso_fuzzy_pid"]
    out = {name: float(tuned[name] / base[name]) if base[name] else float("nan") for name in METRIC_COLUMNS[:4]}
    out["Sr"] = float(tuned["Sr"] - base["Sr"])
    return out


def comparison_table(metrics: pd.DataFrame) -> str:
    """Our three controllers beside the paper's two, with the relative change of each."""
    rows = metrics.set_index("controller")
    lines = [f"{'':24s}" + "".join(f"{name:>12s}" for name in METRIC_COLUMNS)]

    def line(label, values):
        return f"{label:24s}" + "".join(f"{values[name]:12.4g}" for name in METRIC_COLUMNS)

    for controller in rows.index:
        lines.append(line(controller, rows.loc[controller]))
    for controller, values in PAPER.items():
        lines.append(line(f"paper {controller}", values))
    ours = ratios(metrics)
    paper = ratios(pd.DataFrame([{"controller": name, **values} for name, values in PAPER.items()]))

    def change(values):
        cells = [f"{(values[name] - 1) * 100:+11.1f}%" for name in METRIC_COLUMNS[:4]]
        return "".join(cells) + f"{values['Sr']:+12.4f}"

    lines.append(f"{'change ours (tuned/base)':24s}" + change(ours))
    lines.append(f"{'change paper':24s}" + change(paper))
    feasible = bool(rows.loc["pso_fuzzy_pid", "feasible"])
    lines.append(f"tuned fuzzy PID feasible (energy and saturation constraints): {feasible}")
    return "\n".join(lines)
