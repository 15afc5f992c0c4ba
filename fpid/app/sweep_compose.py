"""Hydra's config loader with one composition per distinct set of config-group choices in a process.

A seed sweep's jobs choose the same config groups and override the same keys; only plain values differ.
Hydra composes each job from the YAML files again (about 0.1 s). This loader composes the first such job
with Hydra, keeps a copy, and makes every later one from it by Hydra's own override step on the values
that differ, its override lists and its override_dirname. Anything else (another group, a key added or
deleted, a dict or list value, a hydra.* value, a repeated key) goes to Hydra unchanged.
It lives here, not in hydra_plugins/: Hydra re-executes its plugin modules when it scans them, which would
empty the cache in every launcher process.
"""

import copy

from hydra._internal.config_loader_impl import ConfigLoaderImpl, get_overrides_dirname
from hydra.core.override_parser.overrides_parser import OverridesParser
from hydra.core.override_parser.types import OverrideType
from omegaconf import DictConfig, OmegaConf, open_dict

PLAIN = (bool, int, float, str, type(None))
_COMPOSED: dict = {}  # (search path, config, hydra overrides, signature) -> (parsed overrides, config), per process


def signature(loader: ConfigLoaderImpl, parsed) -> tuple:
    """The overridden keys in order, with the value where the key is a config group (a choice of files)."""
    keys = []
    for override in parsed:
        key = override.key_or_group
        group = loader.repository.group_exists(key.lstrip("+~"))
        keys.append((key, override.type, override.get_value_element_as_str() if group else None))
    return tuple(keys)


def plain(override) -> bool:
    """A value change of a non-hydra key to a bool, number, string or null: Hydra sets it, merging nothing."""
    return (override.type == OverrideType.CHANGE and not override.is_sweep_override()
            and not override.is_hydra_override() and isinstance(override.value(), PLAIN))


class CachingConfigLoader(ConfigLoaderImpl):
    """ConfigLoaderImpl whose load_sweep_config reuses an earlier job's composition when only plain values differ."""

    def load_sweep_config(self, master_config: DictConfig, sweep_overrides: list[str]) -> DictConfig:
        """The job's config, equal to Hydra's own (tests/test_sweep_compose.py compares them)."""
        parsed = OverridesParser.create().parse_overrides(list(sweep_overrides))
        keys = signature(self, parsed)
        hydra_overrides = tuple(OmegaConf.to_container(master_config.hydra.overrides.hydra))
        path = tuple((element.provider, element.path) for element in self.config_search_path.get_path())
        entry = (path, master_config.hydra.job.config_name, hydra_overrides, keys)
        cached = _COMPOSED.get(entry)
        changed = None if cached is None else [new for old, new in zip(cached[0], parsed)
                                               if old.input_line != new.input_line]
        if changed is None or len({key for key, _, _ in keys}) < len(keys) or not all(map(plain, changed)):
            config = super().load_sweep_config(master_config, sweep_overrides)
            _COMPOSED[entry] = (parsed, copy.deepcopy(config))
            return config
        config = copy.deepcopy(cached[1])
        ConfigLoaderImpl._apply_overrides_to_config(changed, config)
        task = [override for override in parsed if not override.is_hydra_override()]
        with open_dict(config.hydra):
            config.hydra.overrides.task = [override.input_line for override in task]
            names = config.hydra.job.config.override_dirname
            config.hydra.job.override_dirname = get_overrides_dirname(
                overrides=task, kv_sep=names.kv_sep, item_sep=names.item_sep, exclude_keys=names.exclude_keys)
        OmegaConf.copy_cache(from_config=master_config, to_config=config)
        return config
