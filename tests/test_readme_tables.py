"""The README's result tables are generated: the committed README is what analysis.readme_tables makes of its inputs."""

from pathlib import Path

import pandas as pd
import pytest

from analysis.readme_sections import SECTIONS
from analysis.readme_tables import DATA, MARK, README, readme_tables, render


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
