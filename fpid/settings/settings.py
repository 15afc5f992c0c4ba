"""Settings: everything one run needs, parsed from a composed config and validated before any work starts."""

import os
from dataclasses import dataclass, field, replace

import numpy as np

from fpid.settings.fitness import FitnessSettings, parse_bounds
from fpid.settings.given import GivenController, parse_given
from fpid.settings.options import OptimizerSettings
from fpid.settings.sections import ControllerSettings, PlantSettings, SimSettings
from fpid.settings.values import number, plain

SAMPLE_ARRAYS = 3  # command, disturbance and noise: per sample, in the parent and in every worker
TRACE_ARRAYS = 2 * 9 * 3  # three controllers' traces of nine fields, as arrays and as DataFrames


def memory_estimate(sim: SimSettings, workers: int) -> float:
    """Bytes a run holds at once for its sampled signals and traces."""
    return sim.samples * 8.0 * (SAMPLE_ARRAYS * (workers + 1) + TRACE_ARRAYS)


def check_memory(sim: SimSettings, workers: int, limit_gb) -> None:
    """ValueError naming sim.duration / sim.dt when the estimate exceeds memory_limit_gb (null: half the RAM)."""
    if limit_gb is None:
        limit = 0.5 * os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES")
    else:
        limit = number({"limit": limit_gb}, "limit", "memory_limit_gb", above=0.0) * 1e9
    estimate = memory_estimate(sim, workers)
    if estimate > limit:
        raise ValueError(f"sim.duration / sim.dt: {sim.samples:,} samples need about {estimate / 1e9:.3g} GB with "
                         f"{workers} workers, above the limit of {limit / 1e9:.3g} GB; shorten sim.duration, widen "
                         "sim.dt, or raise memory_limit_gb on purpose")


@dataclass(frozen=True)
class Settings:
    """Everything one run needs, validated before any work starts."""

    plant: PlantSettings
    controller: ControllerSettings
    sim: SimSettings
    fitness: FitnessSettings
    optimizer: OptimizerSettings
    bounds: np.ndarray = field(repr=False)
    seed: int = 0
    workers: int = 1
    given: GivenController | None = None  # with optimizer.budget=0: the controller evaluated as the tuned row

    @classmethod
    def parse(cls, cfg) -> "Settings":
        """Validate a composed config (DictConfig or mapping); raises ValueError naming the key."""
        if isinstance(cfg, Settings):
            return cfg
        cfg = plain(cfg)
        settings = cls(
            plant=PlantSettings.parse(cfg),
            controller=ControllerSettings.parse(cfg),
            sim=SimSettings.parse(cfg),
            fitness=FitnessSettings.parse(cfg),
            optimizer=OptimizerSettings.parse(cfg),
            bounds=parse_bounds(cfg),
            seed=number(cfg, "seed", "", minimum=0, integer=True, default=0),
            workers=number(cfg, "workers", "", minimum=1, integer=True, default=1),
        )
        check_memory(settings.sim, settings.workers, cfg.get("memory_limit_gb"))
        given = parse_given(cfg, settings.controller.baseline, settings.optimizer.budget)
        return settings if given is None else replace(settings, given=given)
