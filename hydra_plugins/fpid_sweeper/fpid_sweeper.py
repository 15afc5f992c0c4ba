"""Hydra's basic sweeper, validating one job per distinct set of config-group choices instead of every job."""

import shutil
from pathlib import Path

from hydra._internal.core_plugins.basic_sweeper import BasicSweeper
from hydra.core.override_parser.overrides_parser import OverridesParser


class FpidSweeper(BasicSweeper):
    """The basic sweeper; a seed sweep of 25 jobs composes its config once before launching, not 25 times.

    Jobs that choose the same config groups and override the same keys differ only in values, which
    fpid.sweep_check.ValidateSweep checks for every job; one of them composed stands for all.
    """

    def validate_batch_is_legal(self, batch) -> None:
        """Compose one job of each distinct (group choices, overridden keys) in the batch."""
        loader = self.hydra_context.config_loader
        parser = OverridesParser.create()
        seen = set()
        for overrides in batch:
            signature = []
            for override in parser.parse_overrides(list(overrides)):
                key = override.key_or_group
                group = loader.repository.group_exists(key.lstrip("+~"))
                signature.append((key, override.get_value_element_as_str() if group else None))
            signature = tuple(sorted(signature))
            if signature not in seen:
                seen.add(signature)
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
