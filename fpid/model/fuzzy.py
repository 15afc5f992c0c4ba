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


SLOTS = 4  # at most four distinct consequent sets fire in one input cell
SLOT_FIELDS = 11  # corner masks (4), area w(c1 - c2 w), moment w(m1 + w(m2 + m3 w)), adjacency, overlap centre
CELL_FIELDS = 1 + SLOTS * SLOT_FIELDS  # slot count, then the slots


def build_slot_table(rules: np.ndarray) -> np.ndarray:
    """Per output and input cell (3, 6, 6): count and slots of the distinct fired sets, flattened.

    A fired set k (peak k - 3) clipped at w has area w(c1 - c2 w) and moment w(m1 + w(m2 + m3 w)):
    a full triangle inside the universe, a half one at either end; adjacent sets overlap on
    the unit interval between their peaks by h - h^2, h = min(w_left, w_right, 1/2).
    """
    table = np.zeros((3, 6, 6, CELL_FIELDS))
    constants = set_constants()
    for o, i, j in np.ndindex(3, 6, 6):
        corners = (rules[o, i, j], rules[o, i + 1, j], rules[o, i, j + 1], rules[o, i + 1, j + 1])
        distinct = sorted(set(int(c) for c in corners))
        table[o, i, j, 0] = len(distinct)
        for slot, k in enumerate(distinct):
            row = table[o, i, j, 1 + slot * SLOT_FIELDS: 1 + (slot + 1) * SLOT_FIELDS]
            row[:4] = [1.0 if c == k else 0.0 for c in corners]
            row[4:9] = constants[k, :5]
            row[9] = 1.0 if slot > 0 and distinct[slot - 1] == k - 1 else 0.0
            row[10] = constants[k, 5]
    return table.ravel()


def set_constants() -> np.ndarray:
    """Per output set k (7, 6): c1, c2 (area), m1, m2, m3 (moment) and the overlap centre peak - 1/2."""
    constants = np.zeros((7, 6))
    for k in range(7):
        peak = k - UNIVERSE
        sign = 1.0 if k == 0 else (-1.0 if k == 6 else 0.0)
        c1, c2 = (1.0, 0.5) if sign else (2.0, 1.0)
        constants[k] = c1, c2, peak * c1 + 0.5 * sign, -peak * c2 - 0.5 * sign, sign / 6.0, peak - 0.5
    return constants


CORNER_BITS = 3  # a set index 0..6 in three bits


def pack_corners(rules: np.ndarray) -> np.ndarray:
    """Per input cell i * 6 + j (36,): the four corner rules of each output, 3 bits each, at bit 3 (4 o + corner)."""
    packed = np.zeros(36, dtype=np.int64)
    for i, j in np.ndindex(6, 6):
        for o in range(3):
            corners = (rules[o, i, j], rules[o, i + 1, j], rules[o, i, j + 1], rules[o, i + 1, j + 1])
            for corner, k in enumerate(corners):
                packed[i * 6 + j] |= int(k) << (CORNER_BITS * (4 * o + corner))
    return packed


SLOT_TABLE = build_slot_table(RULES)
PACKED_RULES = pack_corners(RULES)


@njit(cache=True, inline="always")
def _left_set(x):
    """Index of the left one of the two active sets at x, and x's fraction towards the right one."""
    shifted = min(max(x, -UNIVERSE), UNIVERSE) + UNIVERSE
    index = min(int(shifted), 5)
    return index, shifted - index


@njit(cache=True, inline="always")
def infer_scalar(e, ec, table, out):
    """Corrections (dKp, dKi, dKd) into out (3,) for normalised e, ec: exact centroid, closed form."""
    i, fe = _left_set(e)
    j, fc = _left_set(ec)
    w00 = min(1.0 - fe, 1.0 - fc)
    w10 = min(fe, 1.0 - fc)
    w01 = min(1.0 - fe, fc)
    w11 = min(fe, fc)
    for o in range(3):
        cell = ((o * 6 + i) * 6 + j) * CELL_FIELDS
        area = 0.0
        moment = 0.0
        previous = 0.0
        for s in range(int(table[cell])):
            f = cell + 1 + s * SLOT_FIELDS
            w = max(max(table[f] * w00, table[f + 1] * w10), max(table[f + 2] * w01, table[f + 3] * w11))
            h = min(min(previous, w), 0.5) * table[f + 9]
            overlap = h - h * h
            area += w * (table[f + 4] - table[f + 5] * w) - overlap
            moment += w * (table[f + 6] + w * (table[f + 7] + table[f + 8] * w)) - table[f + 10] * overlap
            previous = w
        out[o] = moment / area


@njit(cache=True)
def _infer_flat(e, ec, table, out):
    """Corrections for flat arrays e, ec (n,) into out (n, 3)."""
    for n in range(e.shape[0]):
        infer_scalar(e[n], ec[n], table, out[n])


def infer(e, ec, rules: np.ndarray = RULES) -> np.ndarray:
    """Mamdani corrections for normalised inputs e, ec (broadcast), shape (..., 3), each in [-3, 3]."""
    e, ec = np.broadcast_arrays(np.asarray(e, dtype=float), np.asarray(ec, dtype=float))
    if not (np.all(np.isfinite(e)) and np.all(np.isfinite(ec))):
        raise ValueError("infer: e and ec must be finite")
    out = np.empty(e.shape + (3,))
    table = SLOT_TABLE if rules is RULES else build_slot_table(rules)
    _infer_flat(np.ascontiguousarray(e).ravel(), np.ascontiguousarray(ec).ravel(), table, out.reshape(-1, 3))
    return out
