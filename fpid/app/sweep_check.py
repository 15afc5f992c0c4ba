"""Hydra callback: validate every job of a basic multirun sweep before the first one starts; note what resume keeps."""

import itertools
import sys
from pathlib import Path

from hydra._internal.core_plugins.basic_sweeper import BasicSweeper
from hydra.core.override_parser.overrides_parser import OverridesParser
from hydra.experimental.callback import Callback
from omegaconf import DictConfig, OmegaConf

from fpid.app import sweep_signals
from fpid.app.sweep_resume import check_planned, take_snapshot
from fpid.settings.settings import Settings


def job_config(base: dict, overrides: list[str], parser: OverridesParser) -> DictConfig:
    """base with one job's value overrides applied (config-group choices are left to the job)."""
    cfg = OmegaConf.create(base)
    for text in overrides:
        override = parser.parse_override(text)
        key = override.key_or_group
        if key.startswith("hydra") or override.is_delete():
            continue
        value = override.value()
        current = OmegaConf.select(cfg, key, default=None)
        if isinstance(current, DictConfig) or (current is None and isinstance(value, str)):
            continue
        OmegaConf.update(cfg, key, value, force_add=True)
    return cfg


class ValidateSweep(Callback):
    """A bad value in any job of a sweep stops the sweep before any job runs."""

    def on_multirun_start(self, config: DictConfig, **kwargs) -> None:
        """Expand the sweep like the basic sweeper and validate each job's settings."""
        parser = OverridesParser.create()
        task = list(config.hydra.overrides.task)
        jobs = itertools.chain.from_iterable(BasicSweeper.split_arguments(parser.parse_overrides(task), None))
        base = OmegaConf.to_container(config, resolve=False)
        base.pop("hydra", None)
        planned = [list(overrides) for overrides in jobs]
        for number, overrides in enumerate(planned):
            try:
                Settings.parse(job_config(base, overrides, parser))
            except ValueError as error:
                print(f"fpid: error: sweep job {number} ({' '.join(overrides)}): {error}", file=sys.stderr)
                sys.exit(2)
        if config.get("resume", False):
            kept = take_snapshot(Path(config.hydra.sweep.dir))
            try:  # refused here, before the line below says the complete jobs are skipped
                check_planned(Path(config.hydra.sweep.dir), planned)
            except ValueError as error:
                print(f"fpid: error: {error}", file=sys.stderr)
                sys.exit(2)
            print(f"fpid: resuming the sweep in {config.hydra.sweep.dir}: {kept} complete jobs are skipped")
        sweep_signals.install(Path(config.hydra.sweep.dir))
