"""Mamdani layer: rule table against the paper, inference against scikit-fuzzy."""

import re
from pathlib import Path

import numpy as np
import pytest
import skfuzzy

from fpid.model.fuzzy import RULES, TERMS, infer, membership, parse_rule_table

PAPER = Path(__file__).resolve().parents[2] / "shared" / "paper" / "000_547cdc08aa33f24f.txt"
TABLE_II = Path(__file__).resolve().parent / "data" / "paper_table_ii.tex"  # verbatim copy of the paper's Table II


def paper_table_cells() -> list[list[str]]:
    """Table II cells straight from the paper's LaTeX, rows e = NB..PB."""
    text = TABLE_II.read_text()
    body = text[text.index(r"\caption{Model comparison"):]
    rows = []
    for line in body.splitlines():
        cells = re.findall(r"\b([NPZ][BMSO]/[NPZ][BMSO]/[NPZ][BMSO])\b", line)
        if len(cells) == 7:
            rows.append(cells)
        if len(rows) == 7:
            break
    return rows


@pytest.mark.skipif(not PAPER.is_file(), reason="paper source not beside the repository")
def test_the_table_copy_is_verbatim_from_the_paper():
    copy = TABLE_II.read_text().split("\n", 1)[1].strip()
    assert copy in PAPER.read_text()


def test_rule_table_matches_the_paper_cell_by_cell():
    rows = paper_table_cells()
    assert len(rows) == 7
    for i, row in enumerate(rows):
        for j, cell in enumerate(row):
            expected = [TERMS.index(term) for term in cell.split("/")]
            assert [RULES[o, i, j] for o in range(3)] == expected, (TERMS[i], TERMS[j], cell)


def test_rule_table_spot_cells_as_printed():
    # e = NB, ec = NB -> PB/NB/PS; e = ZO, ec = ZO -> ZO/PS/ZO; e = PB, ec = PB -> NB/ZO/PS
    assert [TERMS[RULES[o, 0, 0]] for o in range(3)] == ["PB", "NB", "PS"]
    assert [TERMS[RULES[o, 3, 3]] for o in range(3)] == ["ZO", "PS", "ZO"]
    assert [TERMS[RULES[o, 6, 6]] for o in range(3)] == ["NB", "ZO", "PS"]


def test_parse_rejects_a_bad_cell():
    with pytest.raises(ValueError, match="cell"):
        parse_rule_table("\n".join(["PB/NB/XX " * 7] * 7))


def skfuzzy_infer(e: float, ec: float, universe: np.ndarray) -> np.ndarray:
    """Mamdani min/max/centroid with scikit-fuzzy's membership and defuzzification."""
    sets = [skfuzzy.trimf(universe, [k - 1, k, k + 1]) for k in range(-3, 4)]
    degree_e = [skfuzzy.interp_membership(universe, m, np.clip(e, -3, 3)) for m in sets]
    degree_ec = [skfuzzy.interp_membership(universe, m, np.clip(ec, -3, 3)) for m in sets]
    result = []
    for o in range(3):
        aggregate = np.zeros_like(universe)
        for i in range(7):
            for j in range(7):
                strength = min(degree_e[i], degree_ec[j])
                if strength > 0:
                    aggregate = np.fmax(aggregate, np.fmin(strength, sets[RULES[o, i, j]]))
        result.append(skfuzzy.defuzz(universe, aggregate, "centroid"))
    return np.array(result)


def test_infer_matches_scikit_fuzzy_on_random_points():
    rng = np.random.default_rng(7)
    points = rng.uniform(-3.6, 3.6, (150, 2))
    points[:6] = [[0, 0], [3, 3], [-3, -3], [0.5, -0.5], [2.5, 1.0], [-4, 5]]
    universe = np.linspace(-3, 3, 6001)
    ours = infer(points[:, 0], points[:, 1])
    reference = np.array([skfuzzy_infer(e, ec, universe) for e, ec in points])
    assert np.max(np.abs(ours - reference)) < 1e-3


def test_infer_broadcasts_and_stays_in_the_universe():
    e = np.linspace(-5, 5, 11)[:, None]
    ec = np.linspace(-5, 5, 13)[None, :]
    out = infer(e, ec)
    assert out.shape == (11, 13, 3)
    assert np.all(out >= -3) and np.all(out <= 3)
    assert infer(0.3, -0.2).shape == (3,)


def test_infer_clips_inputs_outside_the_universe():
    np.testing.assert_array_equal(infer(7.0, -9.0), infer(3.0, -3.0))


def test_infer_at_a_grid_point_is_the_consequent_peak_centroid():
    # at e = ZO, ec = ZO only one rule fires fully: ZO/PS/ZO -> centroids 0, 1, 0
    np.testing.assert_allclose(infer(0.0, 0.0), [0.0, 1.0, 0.0], atol=1e-12)


def test_infer_rejects_non_finite_input():
    with pytest.raises(ValueError, match="finite"):
        infer(np.nan, 0.0)


def test_membership_partition_of_unity_inside_the_universe():
    x = np.linspace(-3, 3, 101)
    degrees = membership(x)
    assert degrees.shape == (101, 7)
    np.testing.assert_allclose(degrees.sum(axis=-1), 1.0)
    np.testing.assert_allclose(membership(-10.0), membership(-3.0))
