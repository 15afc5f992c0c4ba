"""Mamdani fuzzy layer of the paper (section IV): triangular sets, Table II, exact centroid."""

import numpy as np
from numba import njit

TERMS = ("NB", "NM", "NS", "ZO", "PS", "PM", "PB")
OUTPUTS = ("dkp", "dki", "dkd")
UNIVERSE = 3.0

# Paper Table II, rows e = NB..PB, columns ec = NB..PB, cells "dKp/dKi/dKd", as printed.
PAPER_TABLE = """
PB/NB/PS PB/NB/NS PM/NM/NB PM/NM/NB PS/NS/NB ZO/ZO/NM ZO/ZO/PS
PB/NB/ZO PB/NM/NS PM/NS/NM PS/NS/NM PS/ZO/NS ZO/PS/NS NS/PS/ZO
PM/NM/ZO PM/NM/NS PM/NS/NS PS/ZO/NS ZO/PS/NS NS/PM/NS NS/PM/ZO
PM/NM/ZO PM/NS/ZO PS/ZO/ZO ZO/PS/ZO NS/PS/ZO NM/PM/ZO NM/PB/ZO
PS/ZO/PB PS/ZO/NS ZO/PS/PS NS/PS/PS NS/PM/PS NM/PB/PS NM/PB/PB
PS/ZO/PB ZO/ZO/PM NS/PS/PM NM/PM/PM NM/PM/PS NM/PB/PS NB/PB/PB
ZO/NB/PS ZO/NB/NS NM/NM/NB NM/NM/NB NM/NS/NB NB/ZO/NM NB/ZO/PS
"""


def parse_rule_table(text: str) -> np.ndarray:
    """Parse a 7x7 table of 'A/B/C' cells into term indices, shape (3 outputs, 7 e, 7 ec)."""
    rows = [line.split() for line in text.strip().splitlines()]
    if len(rows) != 7 or any(len(row) != 7 for row in rows):
        raise ValueError("rule table: expected 7 rows of 7 cells")
    table = np.empty((3, 7, 7), dtype=np.int64)
    for i, row in enumerate(rows):
        for j, cell in enumerate(row):
            terms = cell.split("/")
            if len(terms) != 3 or any(term not in TERMS for term in terms):
                raise ValueError(f"rule table: cell ({TERMS[i]}, {TERMS[j]}) is {cell!r}, expected A/B/C of {TERMS}")
            for output, term in enumerate(terms):
                table[output, i, j] = TERMS.index(term)
    return table


RULES = parse_rule_table(PAPER_TABLE)


def membership(x) -> np.ndarray:
    """Degrees of the seven unit-spaced triangles (peaks -3..3) at x clipped to [-3, 3], shape (..., 7)."""
    x = np.clip(np.asarray(x, dtype=float), -UNIVERSE, UNIVERSE)
    peaks = np.arange(-3.0, 4.0)
    return np.clip(1.0 - np.abs(x[..., None] - peaks), 0.0, 1.0)


@njit(cache=True, inline="always")
def _left_set(x):
    """Index of the left one of the two active sets at x, and x's fraction towards the right one."""
    shifted = min(max(x, -UNIVERSE), UNIVERSE) + UNIVERSE
    index = min(int(shifted), 5)
    return index, shifted - index


@njit(cache=True, inline="always")
def _centroid(strengths):
    """Exact centroid over [-3, 3] of the max of unit triangles clipped at strengths (7,)."""
    area = 0.0
    moment = 0.0
    for m in range(6):
        a = strengths[m]
        b = strengths[m + 1]
        if a == 0.0 and b == 0.0:
            continue
        h = min(a, b, 0.5)
        overlap = h - h * h
        piece = a + b - 0.5 * (a * a + b * b) - overlap
        local = 0.5 * a - 0.5 * a * a + a * a * a / 6.0 + 0.5 * b - b * b * b / 6.0 - 0.5 * overlap
        area += piece
        moment += local + (m - UNIVERSE) * piece
    return moment / area


@njit(cache=True, inline="always")
def infer_scalar(e, ec, rules, strengths, out):
    """Corrections (dKp, dKi, dKd) into out (3,) for normalised e, ec; strengths is (3, 7) scratch."""
    i, fe = _left_set(e)
    j, fc = _left_set(ec)
    w00 = min(1.0 - fe, 1.0 - fc)
    w10 = min(fe, 1.0 - fc)
    w01 = min(1.0 - fe, fc)
    w11 = min(fe, fc)
    for o in range(3):
        s = strengths[o]
        for k in range(7):
            s[k] = 0.0
        k = rules[o, i, j]
        s[k] = max(s[k], w00)
        k = rules[o, i + 1, j]
        s[k] = max(s[k], w10)
        k = rules[o, i, j + 1]
        s[k] = max(s[k], w01)
        k = rules[o, i + 1, j + 1]
        s[k] = max(s[k], w11)
        out[o] = _centroid(s)


@njit(cache=True)
def _infer_flat(e, ec, rules, out):
    """Corrections for flat arrays e, ec (n,) into out (n, 3)."""
    strengths = np.zeros((3, 7))
    for n in range(e.shape[0]):
        infer_scalar(e[n], ec[n], rules, strengths, out[n])


def infer(e, ec, rules: np.ndarray = RULES) -> np.ndarray:
    """Mamdani corrections for normalised inputs e, ec (broadcast), shape (..., 3), each in [-3, 3]."""
    e, ec = np.broadcast_arrays(np.asarray(e, dtype=float), np.asarray(ec, dtype=float))
    if not (np.all(np.isfinite(e)) and np.all(np.isfinite(ec))):
        raise ValueError("infer: e and ec must be finite")
    out = np.empty(e.shape + (3,))
    _infer_flat(np.ascontiguousarray(e).ravel(), np.ascontiguousarray(ec).ravel(), rules, out.reshape(-1, 3))
    return out
