"""Settings: everything one run needs, parsed from a composed config and validated before any work starts."""

from dataclasses import dataclass, field, replace

import numpy as np

from fpid.settings.fitness import FitnessSettings, parse_bounds
from fpid.settings.given import GivenController, parse_given
from fpid.settings.known import APP_KEYS, Recorder, unknown_key_error
from fpid.settings.memory import check_memory
from fpid.settings.options import OptimizerSettings
from fpid.settings.sections import ControllerSettings, PlantSettings, SimSettings
from fpid.settings.values import boolean, number, plain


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
        cfg = Recorder(plain(cfg))  # notes every key read, so that any other key is refused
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
        flags = {key: boolean(cfg, key, "", key not in ("resume", "overwrite", "debug")) for key in APP_KEYS[1:]}
        cfg.get(APP_KEYS[0])
        check_memory(settings.sim.samples, 1 + len(settings.fitness.scenarios), settings.workers,
                     settings.optimizer.budget, flags["figures"], flags["traces"], cfg.get("memory_limit_gb"))
        given = parse_given(cfg, settings.controller.baseline, settings.optimizer.budget)
        unread = cfg.unread()
        if unread:
            raise unknown_key_error(unread, sorted(cfg.read))
        return settings if given is None else replace(settings, given=given)
