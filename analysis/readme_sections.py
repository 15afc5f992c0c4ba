"""The generated parts of README.md, each made from recorded CSV inputs (tests/data/readme/) by one function."""

from pathlib import Path

import pandas as pd

from analysis.common import helper_module
from analysis.optimizers import summary
from fpid.names import METRIC_COLUMNS
from fpid.paper import PAPER, PAPER_FIGURE_TEXT
from fpid.settings.compose import compose
from fpid.settings.settings import Settings
from fpid.store.captions import OPTIMIZER_NAMES

MINUS = "\N{MINUS SIGN}"
OWN_TIME_LIMIT = 0.1  # the optimizer issue's limit on an optimizer's own time against the closed loops'


def signed(value: float, form: str) -> str:
    """A signed number with a typographic minus."""
    return f"{value:+{form}}".replace("-", MINUS)


def percent(ours: float, paper: float) -> str:
    """Ours against the paper's, in per cent (whole per cents from 10 % on)."""
    change = (ours / paper - 1.0) * 100.0
    return signed(change, ".0f" if abs(change) >= 10 else ".1f") + " %"


def metric_cells(values: dict) -> list[str]:
    """ITAE, Ts, OS, Eu, Sr of one of our controllers as the Results table prints them."""
    return [f"{values['ITAE']:.4f}", f"{values['Ts']:.3f}", f"{values['OS']:.4f}", f"{values['Eu']:.0f}",
            f"{values['Sr']:.4f}"]


def paper_cells(values: dict) -> list[str]:
    """The paper's printed numbers as printed (blank where it gives none)."""
    return [f"{values[name]:g}" if name in values else "" for name in METRIC_COLUMNS]


def difference_cells(ours: dict, paper: dict) -> list[str]:
    """Ours against the paper's table: per cent, Sr as a difference."""
    return [percent(ours[name], paper[name]) for name in METRIC_COLUMNS[:4]] + [signed(ours["Sr"] - paper["Sr"], ".4f")]


def row(label: str, cells: list[str]) -> str:
    """One markdown table row."""
    return "| " + " | ".join([label, *cells]) + " |"


def table_lines(frame: pd.DataFrame) -> str:
    """A DataFrame of ready cells as a markdown table in the README's style."""
    lines = ["| " + " | ".join(frame.columns) + " |", "| " + " | ".join("---" for _ in frame.columns) + " |"]
    return "\n".join(lines + [row(str(cells[0]), [str(cell) for cell in cells[1:]])
                              for cells in frame.itertuples(index=False)])


def paper_run(data: Path) -> str:
    """The Results table: our three controllers of the seed-0 paper run beside the paper's rows, and the tuned gains."""
    run = pd.read_csv(data / "paper_run.csv").set_index("controller")
    pid, base, tuned = (run.loc[name].to_dict() for name in ("pid", "fuzzy_pid", "pso_fuzzy_pid"))
    lines = ["| | ITAE | Ts (s) | OS | Eu | Sr |", "| --- | --- | --- | --- | --- | --- |",
             row("PID (paper's gains, Ku = 0)", metric_cells(pid)), row("paper PID", ["—"] * 5),
             row("fuzzy PID (baseline)", metric_cells(base)),
             row("paper fuzzy PID, table", paper_cells(PAPER["fuzzy_pid"])),
             row("paper fuzzy PID, figure text", paper_cells(PAPER_FIGURE_TEXT["fuzzy_pid"])),
             row("ours vs paper table", difference_cells(base, PAPER["fuzzy_pid"])),
             row("PSO fuzzy PID", metric_cells(tuned)),
             row("paper PSO fuzzy PID, table", paper_cells(PAPER["pso_fuzzy_pid"])),
             row("paper PSO fuzzy PID, figure text", paper_cells(PAPER_FIGURE_TEXT["pso_fuzzy_pid"])),
             row("ours vs paper table", difference_cells(tuned, PAPER["pso_fuzzy_pid"])), ""]
    names = {"kp0": "Kp0", "ki0": "Ki0", "kd0": "Kd0", "ke": "Ke", "kec": "Kec", "ku": "Ku"}
    gains = ", ".join(f"{label} = {tuned[name]:.3g}" for name, label in names.items())
    lines.append(f"Tuned parameters: {gains}, {'feasible' if tuned['feasible'] else 'not feasible'}.")
    return "\n".join(lines)


def fuzzy_layer(data: Path) -> str:
    """The fuzzy layer's share of the effort (tuned and baseline) and the tuned plain PID it beats."""
    table = pd.read_csv(data / "fuzzy_layer.csv").set_index("term")
    fuzzy = [term for term in table.index if term.startswith("fuzzy")]
    tuned_share, base_share = table.loc[fuzzy, "tuned_share"].sum(), table.loc[fuzzy, "baseline_share"].sum()
    run = pd.read_csv(data / "paper_run.csv").set_index("controller").loc["pso_fuzzy_pid"]
    plain = table.loc["plain PID"]
    return (f"On the calibrated problem the tuned Ku is {run.ku:.3g}, the fuzzy terms carry {tuned_share * 100:.0f} % "
            f"of the tuned effort ({base_share * 100:.1f} % at the baseline), and a PSO-tuned plain PID (Kp0, Ki0, "
            f"Kd0; same swarm, seed, constraints) reaches J {plain.J:.3f} with ITAE {plain.ITAE:.3f} and Ts "
            f"{plain.Ts:.3f} s: the six-parameter fuzzy PID is {(1 - run.J / plain.J) * 100:.1f} % better in J and "
            f"{(1 - run.ITAE / plain.ITAE) * 100:.0f} % in ITAE.")


DISPLAY = {"pso": "pso (default)", "random": "random (Sobol)"}


def optimizers(data: Path) -> str:
    """J* and where it lies, the optimizer table at the study's budget, and each optimizer's own time."""
    study = pd.read_csv(data / "optimizers.csv")
    references = pd.read_csv(data / "optimizer_references.csv")
    star = references.loc[references["best J"].idxmin()]
    budget = int(study.budget.iloc[0])
    bounds = Settings.parse(compose("paper")).bounds
    where = []
    for name, index in (("kp0", 0), ("ku", 5)):
        low, high = bounds[index]
        gap = min(star[name] - low, high - star[name]) / (high - low)
        if gap <= 1e-6:  # within a millionth of the range: on it, as far as an optimizer can tell
            where.append(f"on the {name} bound")
        elif gap <= 0.05:
            where.append(f"near the {name} bound")
    table = summary(study)
    table = table.assign(order=table["within 1 % of J*"].str.split("/").str[0].astype(int),
                         fine=table["within 0.1 % of J*"].str.split("/").str[0].astype(int))
    table = table.sort_values(["order", "fine", "median best J"], ascending=[False, False, True])
    shown = pd.DataFrame({"optimizer": [DISPLAY.get(name, name) for name in table.optimizer],
                          "within 1 % of J*": table["within 1 % of J*"], "within 0.1 %": table["within 0.1 % of J*"],
                          "median best J": [f"{value:.3f}" for value in table["median best J"]],
                          "worst": [f"{value:.3f}" for value in table["worst best J"]],
                          "ask+tell / evaluation time": [f"{value:.2g}" for value in
                                                         table["ask+tell / evaluate (median batch)"]],
                          "runs with Ku > 0.5": table["runs in the fuzzy basin (Ku > 0.5)"]})
    own = table.set_index("optimizer")["ask+tell / evaluate (median batch)"]
    within = [name for name in own.index if own[name] <= OWN_TIME_LIMIT]
    return "\n".join([
        f"J* = {star['best J']:.6f} was found by {star.optimizer.upper()} in its {star.budget / budget:g}× reference "
        f"run at Kp0 = {star.kp0:.4g} and Ku = {star.ku:.2f}" + (f", {' and '.join(where)}" if where else "") + ". "
        f"At the paper's budget ({budget} evaluations, {study.groupby('optimizer').size().iloc[0]} seeds each):",
        "", table_lines(shown), "",
        "Each optimizer's own time (its asks and tells) against the closed loops' time, median batch: "
        + ", ".join(f"{spoken(name)} {share(own[name])}" for name in own.sort_values(ascending=False).index)
        + f". The issue's limit of {OWN_TIME_LIMIT * 100:g} % is met only by "
        + " and ".join(spoken(name) for name in within) + "."])


def spoken(name: str) -> str:
    """An optimizer's name in a sentence."""
    return "random search" if name == "random" else OPTIMIZER_NAMES.get(name, name)


def share(ratio: float) -> str:
    """A time ratio as the README says it: '27×' from 1 on, else per cent."""
    return f"{ratio:.2g}×" if ratio >= 1 else f"{ratio * 100:.2g} %"


CHOICE_LABELS = {  # analysis.open_choices' choice -> README row label and how its values read
    "defaults": ("paper experiment", {"paper experiment": ""}),
    "fitness.saturation_tolerance": ("saturation tolerance", {"null": "none (energy only)"}),
    "controller.u_max": ("u_max", {}),
    "sim.dt": ("dt", "ms"),
    "controller.derivative_filter": ("derivative filter", "ms"),
    "controller.derivative_kick": ("derivative kick", {"false": "off"}),
    "controller.kec": ("Kec", {}),
    "output scales": ("output scales", {"x0.5": "×0.5", "x2": "×2"}),
    "bounds.kp0": ("kp0 bounds", {"[50,450]": "50–450", "[50,1000]": "50–1000"}),
    "optimizer.constraints": ("selection", {"feasibility_first": "feasibility first"}),
    "optimizer.topology": ("topology", {"von_neumann": "von Neumann"}),
}


def joined(values: list[str]) -> str:
    """Alternatives side by side ('a / b'), once when they agree."""
    return values[0] if len(set(values)) == 1 else " / ".join(values)


def choice_value(choice: str, values: list[str]) -> str:
    """How a choice's alternatives read in the table."""
    label, spelling = CHOICE_LABELS[choice]
    if spelling == "ms":
        return " / ".join(f"{float(value) * 1000:g}" for value in values) + " ms"
    return " / ".join(spelling.get(value, value) for value in values)


def at_bound(value: float, bound: float, form: str) -> str:
    """A tuned parameter, marked when it sits on its upper bound; below 0.005, 0 (the lower bound of Ku)."""
    return ("0" if abs(value) < 0.005 else f"{value:{form}}") + (" (bound)" if value == bound else "")


def open_choices(data: Path) -> str:
    """The open-choices table (one row per choice, its alternatives side by side) and the ranges it spans."""
    table = pd.read_csv(data / "open_choices.csv", keep_default_na=False)
    bounds = Settings.parse(compose("paper")).bounds
    lines = ["| choice | value | ITAE ratio | Ts ratio | OS ratio | Eu ratio | Sr change | tuned Kp0 | tuned Ku | J |",
             "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |"]
    for choice, group in table.groupby("choice", sort=False):
        kp0_bounds = [float(value.strip("[]").split(",")[1]) if choice == "bounds.kp0" else bounds[0, 1]
                      for value in group.value]
        cells = [CHOICE_LABELS[choice][0], choice_value(choice, list(group.value)),
                 *(joined([f"{value:.3f}" for value in group[name]]) for name in
                   ("ITAE ratio", "Ts ratio", "OS ratio", "Eu ratio")),
                 joined([signed(value, ".4f") for value in group["Sr change"]]),
                 joined([at_bound(value, bound, ".0f") for value, bound in zip(group["tuned kp0"], kp0_bounds)]),
                 joined([at_bound(value, bounds[5, 1], ".2g") for value in group["tuned ku"]]),
                 joined([f"{value:.3f}" for value in group.J])]
        lines.append("| " + " | ".join(cells) + " |")
    itae, ts = table["ITAE ratio"], table["Ts ratio"]
    lines += ["", f"Every row keeps the tuned ITAE within {itae.min():.2f}–{itae.max():.2f} of the baseline's and Ts "
                  f"within {ts.min():.2f}–{ts.max():.2f}."]
    return "\n".join(lines)


SECTIONS = {"paper-run": paper_run, "fuzzy-layer": fuzzy_layer, "optimizers": optimizers,
            "open-choices": open_choices}


if __name__ == "__main__":
    helper_module("analysis.readme_sections", "analysis.readme_tables",
                  "the README parts analysis.readme_tables writes")
