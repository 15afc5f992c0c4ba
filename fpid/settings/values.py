"""Reading values out of a composed config: finite numbers with bounds, sections, choices; errors name the key."""

import math
from collections.abc import Mapping

from omegaconf import DictConfig, OmegaConf


def plain(cfg) -> dict:
    """A plain nested dict from a DictConfig or a mapping."""
    if isinstance(cfg, DictConfig):
        return OmegaConf.to_container(cfg, resolve=True)
    if not isinstance(cfg, Mapping):
        raise ValueError(f"config: expected a mapping, got {type(cfg).__name__}")
    return dict(cfg)


def section(cfg: Mapping, key: str) -> Mapping:
    """The sub-mapping at key; ValueError naming it when missing."""
    value = cfg.get(key.rsplit(".", 1)[-1]) if isinstance(cfg, Mapping) else None
    if not isinstance(value, Mapping):
        raise ValueError(f"{key}: missing section (expected a mapping)")
    return value


def number(section: Mapping, key: str, path: str, *, minimum=None, above=None, integer=False, default=None):
    """A finite number at section[key] with optional bounds; ValueError naming path.key."""
    full = f"{path}.{key}" if path else key
    value = section.get(key, default)
    if value is None or isinstance(value, bool):
        raise ValueError(f"{full}: expected a number, got {value!r}")
    try:
        value = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{full}: expected a number, got {value!r}") from None
    if not math.isfinite(value):
        raise ValueError(f"{full}: expected a finite number, got {value}")
    if integer and value != int(value):
        raise ValueError(f"{full}: expected a whole number, got {value}")
    if minimum is not None and value < minimum:
        raise ValueError(f"{full}: expected a number >= {minimum}, got {value:g}")
    if above is not None and value <= above:
        raise ValueError(f"{full}: expected a number > {above}, got {value:g}")
    return int(value) if integer else value



def choice(values: Mapping, key: str, choices: tuple, default: str, path: str = "optimizer") -> str:
    """values[key] among choices; ValueError naming path.key."""
    value = values.get(key, default)
    if value not in choices:
        raise ValueError(f"{path}.{key}: expected one of {', '.join(choices)}, got {value!r}")
    return value
