"""The README's parts on the optimum: optimizers across budgets, the paper's seeds, the soft measure, the box."""

from pathlib import Path

import numpy as np
import pandas as pd

from analysis.common import find_runs, helper_module, run_config, write_csv
from analysis.readme_sections import MINUS, table_lines
from analysis.run_length import budget_table
from fpid import store
from fpid.names import METRIC_COLUMNS, PARAMETER_NAMES
from fpid.paper import PAPER
from fpid.settings.compose import compose
from fpid.settings.settings import Settings

CLOSE, NEAR = 1e-3, 1e-2  # the optimum issue's targets: within 0.1 % and 1 % of J*
PAPER_CLOSE = 0.05  # tuned ITAE and Ts within 5 % of the paper's
ON_BOUND = 1e-4  # a parameter within this share of its range from a bound sits on it, as far as a search tells
LABELS = {"kp0": "Kp0", "ki0": "Ki0", "kd0": "Kd0", "ke": "Ke", "kec": "Kec", "ku": "Ku"}


def theta_text(row, form: str = ".4g") -> str:
    """The six parameters of a row as 'Kp0 = 600, ...', a value below 1e-3 of Ki0 as 0 (its lower bound)."""
    return ", ".join(f"{label} = {0 if name == 'ki0' and row[name] < 1e-3 else row[name]:{form}}"
                     for name, label in LABELS.items())


def hits(runs: pd.DataFrame, star: float, gap: float) -> int:
    """Runs whose best J is within gap of star."""
    return int((runs["best J"] <= star * (1 + gap)).sum())


def budgets(data: Path) -> str:
    """The four optimizers at 1530..15300 evaluations (hits within 0.1 % and 1 % of J*), J*, own time."""
    study = pd.read_csv(data / "budgets.csv")
    references = pd.read_csv(data / "budgets_references.csv")
    star = float(study["J*"].iloc[0])
    table = budget_table(study, sorted(int(budget) for budget in study.budget.unique()))
    table.columns = [f"{column} evaluations" if column != "optimizer" else column for column in table.columns]
    longest = study[study.budget == study.budget.max()]
    own = longest.groupby("optimizer")["ask+tell share (median batch)"].median()
    trapped = references[references["best J"] > star * (1 + NEAR)]
    reference_budget = int(references.budget.iloc[0])
    reached = references.loc[references["best J"] <= star * (1 + CLOSE), "best J"]
    found = (f"J* = {star:.6f}; the {len(references)} de_cma reference runs ({reference_budget} evaluations, "
             f"{reference_budget // int(study.budget.max())}× the longest) reached {reached.min():.7f} to "
             f"{reached.max():.7f}")
    if len(trapped):
        found += (f" in {len(reached)} of them; {len(trapped)} stopped at "
                  + ", ".join(f"{value:.4f}" for value in trapped["best J"])
                  + " (its DE phase ended in another basin and the hops stay local)")
    lines = [found + ". Runs within 0.1 % (within 1 %) of J*:", "", table_lines(table), "",
             "Each optimizer's own time (asks and tells) against the closed loops' time, median batch at "
             f"{int(study.budget.max())}: " + ", ".join(f"{name} {own[name] * 100:.2g} %" for name in
                                                          own.sort_values(ascending=False).index) + "."]
    return "\n".join(lines)


def metric_row(label: str, values) -> str:
    """One tuned row: ITAE, Ts, OS, Eu, Sr."""
    return "| " + " | ".join([label, f"{values['ITAE']:.4f}", f"{values['Ts']:.3f}", f"{values['OS']:.4f}",
                              f"{values['Eu']:.0f}", f"{values['Sr']:.4f}"]) + " |"


def seeds(data: Path) -> str:
    """Seeds 0-9 of the paper experiment: PSO at 1530 (the paper's method) and de_cma at its default budget."""
    runs = pd.read_csv(data / "seeds.csv")
    star = float(pd.read_csv(data / "budgets.csv")["J*"].iloc[0])
    paper = PAPER["pso_fuzzy_pid"]
    rows = []
    for (name, budget), group in runs.groupby(["optimizer", "budget"], sort=False):
        near = {metric: int((abs(group[metric] / paper[metric] - 1) <= PAPER_CLOSE).sum()) for metric in ("ITAE", "Ts")}
        command = "+experiment=paper" + ("" if name == "pso" else f" optimizer={name}")
        rows.append({"command": f"`{command}`", "budget": budget, "seeds": len(group),
                     "within 0.1 % of J*": hits(group.rename(columns={"J": "best J"}), star, CLOSE),
                     "tuned ITAE within 5 % of the paper's": near["ITAE"],
                     "tuned Ts within 5 %": near["Ts"],
                     "J": f"{group.J.min():.6f}–{group.J.max():.6f}",
                     "ITAE": f"{group.ITAE.min():.4f}–{group.ITAE.max():.4f}",
                     "Ts (s)": f"{group.Ts.min():.3f}–{group.Ts.max():.3f}",
                     "runs with Ku < 0.5": int((group.ku < 0.5).sum())})
    best = runs.loc[runs.J.idxmin()]
    lines = [table_lines(pd.DataFrame(rows)), "",
             f"The tuned row at J* (seed {int(best.seed)} of `{best.optimizer}`, J {best.J:.6f}) beside the paper's:",
             "", "| | ITAE | Ts (s) | OS | Eu | Sr |", "| --- | --- | --- | --- | --- | --- |",
             metric_row("at J* (ours)", best), metric_row("paper PSO fuzzy PID, table", paper), "",
             f"at {theta_text(best)}."]
    return "\n".join(lines)


def soft(data: Path) -> str:
    """fitness.saturation_measure=soft: its J*, where it sits, its J under samples, hits at 1530."""
    study = pd.read_csv(data / "soft.csv")
    references = pd.read_csv(data / "soft_references.csv")
    star_row = references.loc[references["best J"].idxmin()]
    star = float(study["J*"].iloc[0])
    samples_star = float(pd.read_csv(data / "budgets.csv")["J*"].iloc[0])
    bounds = Settings.parse(compose("paper")).bounds
    on = [LABELS[name] for index, name in enumerate(PARAMETER_NAMES)
          if on_bound(star_row[name], *bounds[index]) is not None]
    rows = [{"optimizer": name, "within 0.1 % of the soft J*": f"{hits(runs, star, CLOSE)}/{len(runs)}",
             "within 1 %": f"{hits(runs, star, NEAR)}/{len(runs)}", "median best J": f"{runs['best J'].median():.4f}",
             "worst": f"{runs['best J'].max():.4f}", "runs with Ku < 0.5": int((runs.ku < 0.5).sum())}
            for name, runs in study.groupby("optimizer", sort=False)]
    pso = study[study.optimizer == "pso"]
    return "\n".join([
        f"The soft problem's J* = {star:.6f} (best of {len(references)} de_cma runs at "
        f"{int(references.budget.iloc[0])} evaluations and the study's runs) at {theta_text(star_row, '.6g')}"
        + (f", on the {' and '.join(on)} bound{'s' if len(on) > 1 else ''}" if on else "") + ". Scored with the "
        f"paper's count (`samples`) it is J {star_row['J under samples']:.6f}, "
        f"{'feasible' if star_row['feasible under samples'] else 'not feasible'}, "
        f"{signed_percent(star_row['J under samples'] / samples_star - 1)} against J* = {samples_star:.6f}; Sr "
        f"{star_row['Sr']:.4f}, Sr_soft {star_row['Sr_soft']:.5f}. At the paper's budget "
        f"({int(study.budget.iloc[0])} evaluations, {pso.seed.nunique()} seeds each):", "",
        table_lines(pd.DataFrame(rows)), "",
        "The issue's target for the paper's PSO, 20 of 25 within 0.1 %, is "
        + ("met." if hits(pso, star, CLOSE) >= 20 else f"not met: {hits(pso, star, CLOSE)} of 25.")])


def signed_percent(change: float) -> str:
    """A relative change in per cent with its sign."""
    return f"{change * 100:+.2f} %".replace("-", MINUS)


BOX_LABELS = {"paper": "the paper's", "wide": "wide", "wider": "wider"}


def box(data: Path) -> str:
    """The box study: per box its bounds, best J, parameters, metrics, feasibility, stability, envelope share."""
    table = pd.read_csv(data / "box.csv")
    paper_bounds = Settings.parse(compose("paper")).bounds
    rows = []
    for _, row in table.iterrows():
        changed = [f"{LABELS[name]} ≤ {row[f'{name} upper']:g}" for index, name in enumerate(PARAMETER_NAMES)
                   if row[f"{name} upper"] != paper_bounds[index, 1]]
        rows.append({"box": f"{BOX_LABELS.get(row.box, row.box)}" + (f" ({', '.join(changed)})" if changed else ""),
                     "J": f"{row.J:.6f}", **{LABELS[name]: parameter_cell(row, name) for name in PARAMETER_NAMES},
                     "ITAE": f"{row.ITAE:.4f}", "Ts (s)": f"{row.Ts:.3f}", "OS": f"{row.OS:.4f}",
                     "Eu / baseline": f"{row['Eu / baseline']:.3f}", "Sr": f"{row.Sr:.4f}",
                     "feasible": "yes" if row.feasible else "no", "stable": "yes" if row.stable else "no",
                     "envelope feasible and stable": f"{row['envelope: feasible and stable'] * 100:.1f} %",
                     "seeds reaching it": row["seeds reaching it"]})
    falling = bool(np.all(np.diff(table.J.to_numpy()) < 0))
    sound = "every optimum feasible and stable" if (table.feasible & table.stable).all() else \
        "not every optimum feasible and stable (see the table)"
    first, last = table.iloc[0], table.iloc[-1]
    change = signed_percent(last.J / first.J - 1)
    verdict = (f"J falls from {first.J:.4f} in the paper's box to {last.J:.4f} ({change}) in the widest, {sound}: "
               "the paper's box, not eq. 7, picks the answer." if falling else
               "J does not fall with every widening here.")
    return "\n".join([table_lines(pd.DataFrame(rows)), "", verdict + f" A box's J is the best of its seeds' runs; "
                      f"where few seeds reach it ({last['seeds reaching it']} in the widest) it is an upper bound on "
                      "that box's optimum, so the fall is if anything larger."])


def on_bound(value: float, low: float, high: float) -> float | None:
    """The bound a parameter sits on (within ON_BOUND of its range), else None."""
    for bound in (low, high):
        if abs(value - bound) <= ON_BOUND * (high - low):
            return bound
    return None


def parameter_cell(row, name: str) -> str:
    """A tuned parameter in the box table: its value, or its bound marked '(bound)' when it sits on one."""
    bound = on_bound(row[name], row[f"{name} lower"], row[f"{name} upper"])
    return f"{row[name]:.4g}" if bound is None else f"{bound:g} (bound)"


SECTIONS = {"budgets": budgets, "seeds": seeds, "soft": soft, "box": box}


def record_study(study: Path, data: Path, name: str, scored=None) -> list[Path]:
    """NAME.csv and NAME_references.csv from an analysis.optimizers folder (optimizers.parquet, references.parquet).

    scored(references): more columns for the references (joined on their index), or None.
    """
    columns = ["optimizer", "seed", "budget", "best J", "feasible", *PARAMETER_NAMES,
               "evaluations to within 1 % of J*", "evaluations to within 0.1 % of J*",
               "ask+tell share (median batch)", "wall s", "J*"]
    paths = [data / f"{name}.csv", data / f"{name}_references.csv"]
    write_csv(store.read_table(study / "optimizers.parquet")[columns], paths[0])
    references = store.read_table(study / "references.parquet")[["optimizer", "seed", "budget", "best J", "feasible",
                                                                  *PARAMETER_NAMES]]
    if scored is not None:
        references = references.join(scored(references))
    write_csv(references, paths[1])
    return paths


def samples_scores(references: pd.DataFrame) -> pd.DataFrame:
    """Each reference run's parameters scored with the paper's saturation count (J, feasible, Sr) and its Sr_soft."""
    from fpid.problem.problem import Problem

    thetas = references[list(PARAMETER_NAMES)].to_numpy(float)
    scores = Problem(compose("paper")).evaluate(thetas)
    soft_scores = Problem(compose("paper", ["fitness.saturation_measure=soft"])).evaluate(thetas)
    return pd.DataFrame({"J under samples": scores.J.to_numpy(), "feasible under samples": scores.feasible.to_numpy(),
                         "Sr": scores.Sr.to_numpy(), "Sr_soft": soft_scores.Sr_soft.to_numpy()},
                        index=references.index)


def record_budgets(study: Path, data: Path) -> list[Path]:
    """budgets.csv, budget_references.csv: the study across budgets (SWEEP/optimizers of analysis.optimizers)."""
    return record_study(study, data, "budgets")


def record_soft(study: Path, data: Path) -> list[Path]:
    """soft.csv, soft_references.csv: the soft measure's study, references scored under samples too."""
    return record_study(study, data, "soft", samples_scores)


def record_seeds(sweeps: list[Path], data: Path) -> list[Path]:
    """seeds.csv: the tuned controller of every run below the sweeps (optimizer, budget, seed, metrics, θ)."""
    rows = []
    for sweep in sweeps:
        for run in find_runs(sweep):
            cfg = run_config(run)
            metrics = store.read_table(run / "metrics.parquet").set_index("controller").loc["pso_fuzzy_pid"]
            params = store.read_table(run / "params.parquet").set_index("controller").loc["pso_fuzzy_pid"]
            rows.append({"optimizer": cfg.optimizer.name, "budget": int(cfg.optimizer.budget), "seed": int(cfg.seed),
                         "J": metrics.J, **{name: metrics[name] for name in METRIC_COLUMNS},
                         **{name: params[name] for name in PARAMETER_NAMES}})
    path = data / "seeds.csv"
    write_csv(pd.DataFrame(rows).sort_values(["optimizer", "budget", "seed"], key=order_pso_first), path)
    return [path]


def order_pso_first(column: pd.Series) -> pd.Series:
    """Sort key: the paper's method (pso) before the others."""
    return column.map(lambda value: (value != "pso", value)) if column.name == "optimizer" else column


def record_box(folder: Path, data: Path) -> list[Path]:
    """box.csv: analysis.box's table (FOLDER/box.parquet) with each box's bounds."""
    from analysis.box import BOXES
    table = store.read_table(folder / "box.parquet")
    paper = Settings.parse(compose("paper")).bounds
    for index, name in enumerate(PARAMETER_NAMES):
        table[f"{name} lower"] = [BOXES[box].get(name, paper[index])[0] for box in table.box]
        table[f"{name} upper"] = [BOXES[box].get(name, paper[index])[1] for box in table.box]
    path = data / "box.csv"
    write_csv(table, path)
    return [path]


if __name__ == "__main__":
    helper_module("analysis.readme_optimum", "analysis.readme_tables",
                  "the README parts on the optimum that analysis.readme_tables writes")
