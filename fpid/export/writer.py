"""One export: the C files, the harness, the Makefile, the test vectors and the README, into one folder."""

import re
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from fpid.export import c_header, c_source, harness, readme
from fpid.export.constants import ControllerConstants, controller_constants
from fpid.export.literals import check_precision
from fpid.export.rules import paper_rules
from fpid.names import DIVERGED
from fpid.problem.problem import Problem
from fpid.store.provenance import code_version

SINGLE_TOLERANCE = 1e-3  # of u_max: the single build's harness tolerance per sample (rudder units / u_max)
IDENTIFIER = re.compile(r"[A-Za-z_][A-Za-z0-9_]*")
RESERVED = {"main", "harness", "real", "cell", "minimum", "maximum", "infer", "left_set"}


@dataclass(frozen=True)
class Export:
    """What an export wrote: its folder, prefix, precision, constants and the kernel trace it was checked against."""

    directory: Path
    prefix: str
    precision: str
    constants: ControllerConstants
    u: np.ndarray  # the reference kernel's u over the run's simulation (rudder units)
    tolerance: float  # the harness's per-sample tolerance (rudder units); 0: bit for bit

    def path(self, suffix: str) -> Path:
        """NAME.suffix in the export folder."""
        return self.directory / f"{self.prefix}{suffix}"


def check_prefix(prefix: str) -> str:
    """prefix itself when it is a C identifier the generated names cannot collide with; ValueError otherwise."""
    if not IDENTIFIER.fullmatch(prefix or "") or prefix in RESERVED or prefix.startswith("__"):
        raise ValueError(f"--prefix: expected a C identifier (letters, digits, _; not {', '.join(sorted(RESERVED))}), "
                         f"got {prefix!r}")
    return prefix


def comment_block(provenance: dict) -> str:
    """Provenance as C comment lines (` * key: value`), with any comment terminator defused."""
    return "\n".join(f" * {key}: {str(value).replace('*/', '* /')}" for key, value in provenance.items())


def c_files(problem: Problem, theta, prefix: str, precision: str = "double", provenance: dict | None = None) -> dict:
    """{NAME.h: text, NAME.c: text} of the controller theta (6,) of problem, with the provenance lines given."""
    precision, prefix = check_precision(precision), check_prefix(prefix)
    constants = controller_constants(problem, theta, precision)
    block = comment_block(dict(provenance or {}))
    return {f"{prefix}.h": c_header.header(prefix, constants, precision, block),
            f"{prefix}.c": c_source.source(prefix, constants, paper_rules(), precision, block)}


def export_controller(problem: Problem, theta, directory, precision: str = "double", prefix: str = "pso_fuzzy_pid",
                      provenance: dict | None = None, recorded_u: np.ndarray | None = None) -> Export:
    """Write the controller theta (6,) of problem into directory; ValueError when it diverges in the run's loop."""
    precision, prefix = check_precision(precision), check_prefix(prefix)
    theta = np.asarray(theta, dtype=float)
    constants = controller_constants(problem, theta, precision)
    raw = problem.raw_metrics(theta)[0, 0]
    if raw[DIVERGED]:
        raise ValueError("the controller diverges in the run's own simulation: nothing to export")
    trace = problem.simulate(theta)
    u = trace.u.to_numpy()
    lines = dict(provenance or {})
    lines["precision"] = precision + (" (bit for bit the reference kernel)" if precision == "double" else
                                      " (float: within tolerance of the double kernel)")
    lines["parameters"] = ", ".join(f"{name} = {value!r}" for name, value in zip(problem.names, theta.tolist()))
    version = code_version()
    lines["exported by fpid"] = version.get("git_commit", version.get("package_version", "unknown")) + (
        " (working tree differed from it)" if version.get("git_dirty") else "")
    if recorded_u is not None:
        same = recorded_u.shape == u.shape and np.array_equal(recorded_u.view(np.int64), u.view(np.int64))
        lines["trace check"] = ("the kernel of this code reproduces the run's recorded u (traces.mcap) bit for bit"
                                if same else "WARNING: the kernel of this code does NOT reproduce the run's recorded u "
                                             "(traces.mcap): the export is this code's controller, not the run's")
    tolerance = 0.0 if precision == "double" else SINGLE_TOLERANCE * constants.u_max
    directory = Path(directory)
    directory.mkdir(parents=True, exist_ok=True)
    files = c_files(problem, theta, prefix, precision, lines)
    files["main.c"] = harness.main_source(prefix, precision, tolerance)
    files["Makefile"] = harness.makefile(prefix)
    files["README.md"] = readme.readme(prefix, constants, precision, lines, len(u),
                                       dict(zip(("ITAE (m s^2)", "Ts (s)", "OS", "Eu (rudder units^2 s)", "Sr"),
                                                raw[:5])), tolerance)
    for name, text in files.items():
        (directory / name).write_text(text)
    harness.write_vectors(trace, directory / "test_vectors.csv")
    return Export(directory, prefix, precision, constants, u, tolerance)
