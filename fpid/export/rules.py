"""The fuzzy layer as compact C tables (Table II cells, fired sets, the seven sets), decoded from fpid.model.fuzzy."""

import functools
from dataclasses import dataclass

import numpy as np

from fpid.model.fuzzy import CELL_FIELDS, OUTPUTS, RULES, SLOT_FIELDS, SLOT_TABLE, SLOTS, TERMS, set_constants

CELLS = 6  # input cells per axis: the intervals between the seven set peaks
CORNERS = 4  # (e, ec) corners of a cell: (i, j), (i+1, j), (i, j+1), (i+1, j+1)
SET_FIELDS = ("area_constant", "area_slope", "moment_constant", "moment_slope", "moment_curvature", "overlap_centre")


@dataclass(frozen=True)
class CompactRules:
    """Per output and cell (3, 6, 6): slot count; per slot (..., 4): fired set, corner bit mask, adjacency flag."""

    count: np.ndarray
    set_index: np.ndarray
    corner_mask: np.ndarray
    adjacent: np.ndarray
    set_constants: np.ndarray  # (7, 6): SET_FIELDS per output set NB..PB


def compact_rules(table: np.ndarray = SLOT_TABLE) -> CompactRules:
    """Decode the kernel's flat slot table into compact integer tables, and check they rebuild it exactly."""
    cells = np.asarray(table, dtype=float).reshape(len(OUTPUTS), CELLS, CELLS, CELL_FIELDS)
    constants = set_constants()
    shape = (len(OUTPUTS), CELLS, CELLS, SLOTS)
    count = cells[..., 0].astype(np.int64)
    set_index = np.zeros(shape, dtype=np.int64)
    corner_mask = np.zeros(shape, dtype=np.int64)
    adjacent = np.zeros(shape, dtype=np.int64)
    for o, i, j in np.ndindex(len(OUTPUTS), CELLS, CELLS):
        for slot in range(count[o, i, j]):
            fields = cells[o, i, j, 1 + slot * SLOT_FIELDS: 1 + (slot + 1) * SLOT_FIELDS]
            matches = [k for k in range(len(TERMS)) if np.array_equal(constants[k, :5], fields[4:9])
                       and constants[k, 5] == fields[10]]
            if len(matches) != 1:
                raise ValueError(f"slot table: output {OUTPUTS[o]}, cell ({i}, {j}), slot {slot} matches no single set")
            set_index[o, i, j, slot] = matches[0]
            corner_mask[o, i, j, slot] = sum(int(fields[c] == 1.0) << c for c in range(CORNERS))
            adjacent[o, i, j, slot] = int(fields[9] == 1.0)
    rules = CompactRules(count, set_index, corner_mask, adjacent, constants)
    if not np.array_equal(rebuild(rules).view(np.int64), np.asarray(table, dtype=float).view(np.int64)):
        raise ValueError("slot table: the compact tables do not rebuild the kernel's table bit for bit")
    return rules


@functools.cache
def paper_rules() -> CompactRules:
    """compact_rules of the kernel's own table (Table II), decoded and checked once per process."""
    return compact_rules()


def rebuild(rules: CompactRules) -> np.ndarray:
    """The kernel's flat slot table from the compact tables (the inverse of compact_rules)."""
    cells = np.zeros((len(OUTPUTS), CELLS, CELLS, CELL_FIELDS))
    for o, i, j in np.ndindex(len(OUTPUTS), CELLS, CELLS):
        cells[o, i, j, 0] = rules.count[o, i, j]
        for slot in range(rules.count[o, i, j]):
            row = cells[o, i, j, 1 + slot * SLOT_FIELDS: 1 + (slot + 1) * SLOT_FIELDS]
            row[:4] = [float((rules.corner_mask[o, i, j, slot] >> c) & 1) for c in range(CORNERS)]
            k = rules.set_index[o, i, j, slot]
            row[4:9] = rules.set_constants[k, :5]
            row[9] = float(rules.adjacent[o, i, j, slot])
            row[10] = rules.set_constants[k, 5]
    return cells.ravel()


def table_text(rules_table: np.ndarray = RULES) -> list[str]:
    """Table II as comment lines: rows e = NB..PB, columns ec = NB..PB, cells dKp/dKi/dKd."""
    lines = ["e \\ ec   " + " ".join(f"{term:<8}" for term in TERMS)]
    for i, term in enumerate(TERMS):
        cells = ["/".join(TERMS[rules_table[o, i, j]] for o in range(len(OUTPUTS))) for j in range(len(TERMS))]
        lines.append(f"{term:<8} " + " ".join(f"{cell:<8}" for cell in cells))
    return lines
