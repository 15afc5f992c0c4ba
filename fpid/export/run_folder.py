"""A finished run folder read for export: its config, the chosen controller's parameters and their provenance."""

import json
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from omegaconf import OmegaConf

from fpid.names import PARAMETER_NAMES
from fpid.problem.problem import Problem
from fpid.store.files import RunFileError
from fpid.store.tables import read_table

CONFIG = Path(".hydra") / "config.yaml"
RECORD = "run.json"
PARAMS = "params.parquet"
TRACES = "traces.mcap"


@dataclass
class RunSource:
    """What an export needs from a run: the problem (the oracle's settings), theta (6,) and provenance lines."""

    directory: Path
    controller: str
    problem: Problem
    theta: np.ndarray
    provenance: dict = field(default_factory=dict)


def run_config(directory: Path):
    """The composed config the run used; noise switched off (the C sees measurement = depth + noise)."""
    path = directory / CONFIG
    if not path.is_file():
        raise RunFileError(f"{path}: missing (not a run folder of python -m fpid.run?)")
    cfg = OmegaConf.load(path)
    noise = float(OmegaConf.select(cfg, "sim.disturbance.noise_std", default=0.0) or 0.0)
    if noise != 0.0:
        OmegaConf.update(cfg, "sim.disturbance.noise_std", 0.0)
    return cfg, noise


def run_record(directory: Path) -> dict:
    """run.json as a dict ({} when missing or unreadable: the header then says so)."""
    try:
        return json.loads((directory / RECORD).read_text())
    except (OSError, ValueError):
        return {}


def recorded_u(directory: Path, controller: str) -> np.ndarray | None:
    """The controller's u as the run recorded it in traces.mcap (exact: the file holds each value's repr), or None."""
    path = directory / TRACES
    if not path.is_file():
        return None
    from mcap.reader import make_reader

    try:
        with open(path, "rb") as stream:
            messages = make_reader(stream).iter_messages(topics=[f"/{controller}/state"], log_time_order=False)
            values = [json.loads(message.data)["u"] for _, _, message in messages]
    except Exception as error:  # a damaged trace file only costs the check
        raise RunFileError(f"{path}: unreadable MCAP ({error.__class__.__name__}: {error})") from None
    return np.array(values, dtype=float) if values else None


def load_run(directory, controller: str = "pso_fuzzy_pid") -> RunSource:
    """The run at directory and its row `controller` of params.parquet; RunFileError or ValueError naming it."""
    directory = Path(directory).resolve()
    if not directory.is_dir():
        raise RunFileError(f"{directory}: not a run folder")
    cfg, noise = run_config(directory)
    params = read_table(directory / PARAMS)
    rows = params[params.controller == controller]
    if rows.empty:
        raise ValueError(f"--controller: {directory / PARAMS} has no row {controller!r}; it has "
                         f"{', '.join(map(str, params.controller))}")
    theta = rows.iloc[0][list(PARAMETER_NAMES)].to_numpy(dtype=float)
    record = run_record(directory)
    problem = Problem(cfg)
    provenance = {
        "run folder": str(directory),
        "controller": f"{controller} (params.parquet)",
        "run status": record.get("status", "unknown (no run.json)"),
        "git commit": record.get("git_commit", record.get("package_version", "unknown")) +
        (" (working tree differed from it)" if record.get("git_dirty") else ""),
        "seed": str(problem.settings.seed),
        "overrides": " ".join(record.get("overrides", [])) or "none",
    }
    if noise:
        provenance["sensor noise"] = f"{noise!r} m in the run; the test vectors are noise-free"
    return RunSource(directory, controller, problem, theta, provenance)
