"""The README's result tables are generated: the committed README is what analysis.readme_tables makes of its inputs."""

from pathlib import Path

import pandas as pd
import pytest

from analysis.readme_tables import DATA, MARK, README, SECTIONS, readme_tables, render


def test_the_committed_readme_equals_what_its_recorded_inputs_give():
    text = README.read_text()
    assert {match.group("name") for match in MARK.finditer(text)} == set(SECTIONS)
    assert render(text) == text, "README.md is stale: run python -m analysis.readme_tables"


def test_the_optimizer_counts_are_the_recorded_runs_own():
    study = pd.read_csv(DATA / "optimizers.csv")
    star = pd.read_csv(DATA / "optimizer_references.csv")["best J"].min()
    lines = {line.split(" | ")[0].strip("| ").split(" ")[0]: line for line in SECTIONS["optimizers"](DATA).splitlines()
             if line.startswith("| ") and "/25" in line}
    for name, runs in study.groupby("optimizer"):
        within = int((runs["best J"] <= star * 1.01).sum())  # re-derived from each run's best J and J*
        assert f"| {within}/{len(runs)} |" in lines[name], name
        assert f"| {runs['best J'].median():.3f} |" in lines[name] and f"| {int((runs.ku > 0.5).sum())} |" \
            in lines[name]


def test_the_open_choices_table_holds_the_von_neumann_run():
    table = pd.read_csv(DATA / "open_choices.csv", keep_default_na=False).set_index("value")
    row = [line for line in SECTIONS["open-choices"](DATA).splitlines() if line.startswith("| topology")][0]
    von_neumann = table.loc["von_neumann"]
    for name in ("ITAE ratio", "Ts ratio", "J"):
        assert f"| {von_neumann[name]:.3f} |" in row, name


def test_the_fuzzy_share_is_the_sum_of_the_fuzzy_terms():
    layer = pd.read_csv(DATA / "fuzzy_layer.csv").set_index("term")
    base = layer.loc[["fuzzy P", "fuzzy I", "fuzzy D"], "baseline_share"].sum()
    assert f"({base * 100:.1f} % at the baseline)" in SECTIONS["fuzzy-layer"](DATA)


def test_a_stale_readme_is_rewritten_and_check_does_not_write(tmp_path):
    stale = README.read_text().replace("| tpe | 2/25 |", "| tpe | 9/25 |")
    readme = tmp_path / "README.md"
    readme.write_text(stale)
    assert not readme_tables(True, readme) and readme.read_text() == stale
    assert not readme_tables(False, readme) and readme.read_text() == README.read_text()
    assert readme_tables(True, readme)


def test_an_unknown_marked_part_names_itself():
    with pytest.raises(ValueError, match="no generator for the marked part 'speed'"):
        render("<!-- generated: speed -->\nx\n<!-- end generated: speed -->\n", Path(DATA))


def test_the_budget_counts_are_the_runs_own_reach():
    study = pd.read_csv(DATA / "budgets.csv")
    runs = study[study.optimizer == "de_cma"]
    needed = runs["evaluations to within 0.1 % of J*"].fillna(float("inf"))
    row = [line for line in SECTIONS["budgets"](DATA).splitlines() if line.startswith("| de_cma")][0]
    for budget in (3060, 7650):  # de_cma runs at 15300 only: its shorter budgets are read off the long runs
        assert row.split(" | ")[(3060, 7650).index(budget) + 2].startswith(f"{int((needed <= budget).sum())} ("), budget


def test_the_seed_counts_are_recounted_from_the_tuned_rows():
    seeds = pd.read_csv(DATA / "seeds.csv")
    lines = [line for line in SECTIONS["seeds"](DATA).splitlines() if line.startswith("| `+experiment=paper")]
    for line, (_, runs) in zip(lines, seeds.groupby("optimizer", sort=False)):
        within = int(((runs.ITAE / 0.1473 - 1).abs() <= 0.05).sum())  # the paper's tuned ITAE, as printed
        assert line.split(" | ")[4] == str(within), line


def test_the_soft_hits_are_recounted_from_the_best_j():
    soft = pd.read_csv(DATA / "soft.csv")
    star = min(soft["best J"].min(), pd.read_csv(DATA / "soft_references.csv")["best J"].min())
    text = SECTIONS["soft"](DATA)
    for name, runs in soft.groupby("optimizer"):
        assert f"| {name} | {int((runs['best J'] <= star * 1.001).sum())}/25 |" in text, name
