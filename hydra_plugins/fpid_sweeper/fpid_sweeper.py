"""Hydra's basic sweeper, validating one job per distinct set of config-group choices instead of every job."""

import shutil
from pathlib import Path

from hydra._internal.core_plugins.basic_sweeper import BasicSweeper
from hydra.core.override_parser.overrides_parser import OverridesParser
from hydra.types import HydraContext

from fpid.app.sweep_compose import CachingConfigLoader, signature


class FpidSweeper(BasicSweeper):
    """The basic sweeper; a seed sweep of 25 jobs composes its config once before launching, not 25 times.

    Jobs that choose the same config groups and override the same keys differ only in values, which
    fpid.app.sweep_check.ValidateSweep checks for every job; one of them composed stands for all. The launcher
    gets a CachingConfigLoader, so each of its processes composes such jobs once too.
    """

    def setup(self, *, hydra_context, task_function, config) -> None:
        """The basic sweeper's set-up, with the launcher's config loader made a CachingConfigLoader."""
        loader = CachingConfigLoader(hydra_context.config_loader.config_search_path)
        context = HydraContext(config_loader=loader, callbacks=hydra_context.callbacks)
        super().setup(hydra_context=context, task_function=task_function, config=config)

    def validate_batch_is_legal(self, batch) -> None:
        """Compose one job of each distinct (group choices, overridden keys) in the batch."""
        loader = self.hydra_context.config_loader
        parser = OverridesParser.create()
        seen = set()
        for overrides in batch:
            keys = tuple(sorted(signature(loader, parser.parse_overrides(list(overrides))), key=str))
            if keys not in seen:
                seen.add(keys)
                try:
                    loader.load_sweep_config(self.config, list(overrides))
                except Exception:
                    self._drop_empty_sweep_dir()
                    raise

    def _drop_empty_sweep_dir(self) -> None:
        """A sweep that fails before its first job leaves no folder holding only multirun.yaml."""
        folder = Path(self.config.hydra.sweep.dir)
        if folder.is_dir() and [entry.name for entry in folder.iterdir()] == ["multirun.yaml"]:
            shutil.rmtree(folder)
