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


EXACT_INTEGER = 2**53  # a whole number given as a float is exact only up to this


def number(section: Mapping, key: str, path: str, *, minimum=None, above=None, integer=False, default=None):
    """A finite number at section[key] with optional bounds; ValueError naming path.key."""
    full = f"{path}.{key}" if path else key
    given = section.get(key, default)
    if given is None or isinstance(given, bool):
        raise ValueError(f"{full}: expected a number, got {given!r}")
    try:
        value = float(given)
    except (TypeError, ValueError, OverflowError):
        raise ValueError(f"{full}: expected a number, got {given!r}") from None
    if not math.isfinite(value):
        raise ValueError(f"{full}: expected a finite number, got {value}")
    if integer and value != int(value):
        raise ValueError(f"{full}: expected a whole number, got {value}")
    if integer and not isinstance(given, int) and abs(value) > EXACT_INTEGER:
        raise ValueError(f"{full}: expected a whole number, got {value:g}, a float too large to be exact")
    if minimum is not None and value < minimum:
        raise ValueError(f"{full}: expected a number >= {minimum}, got {value:g}")
    if above is not None and value <= above:
        raise ValueError(f"{full}: expected a number > {above}, got {value:g}")
    return (given if isinstance(given, int) else int(value)) if integer else value


def boolean(section: Mapping, key: str, path: str, default: bool) -> bool:
    """true or false at section[key]; ValueError naming path.key for anything else (maybe, 2, yes_please)."""
    value = section.get(key, default)
    if not isinstance(value, bool):
        raise ValueError(f"{f'{path}.{key}' if path else key}: expected true or false, got {value!r}")
    return value



def choice(values: Mapping, key: str, choices: tuple, default: str, path: str = "optimizer") -> str:
    """values[key] among choices; ValueError naming path.key."""
    value = values.get(key, default)
    if value not in choices:
        raise ValueError(f"{path}.{key}: expected one of {', '.join(choices)}, got {value!r}")
    return value
