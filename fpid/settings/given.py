"""A given controller: evaluated as the tuned row without tuning (optimizer.budget=0), with where it came from."""

from collections.abc import Mapping
from dataclasses import dataclass, field

import numpy as np

from fpid.names import METRIC_NAMES, PARAMETER_NAMES
from fpid.settings.values import number

KEYS = (*PARAMETER_NAMES, "source", "recorded")


@dataclass(frozen=True)
class GivenController:
    """theta (6,): the baseline with the given parameters set; source: where it came from; recorded: its metrics."""

    theta: np.ndarray = field(repr=False)
    source: str | None = None
    recorded: dict = field(default_factory=dict)


def parse_given(cfg: Mapping, baseline: np.ndarray, budget: int) -> GivenController | None:
    """The `given` section (None when every key is null); ValueError naming the key, or optimizer.budget when > 0."""
    values = cfg.get("given")
    if values is None:
        return None
    if not isinstance(values, Mapping):
        raise ValueError(f"given: expected a mapping of {', '.join(KEYS)}, got {values!r}")
    for key in values:
        if key not in KEYS:
            raise ValueError(f"given.{key}: not a key of given (expected {', '.join(KEYS)})")
    chosen = [name for name in PARAMETER_NAMES if values.get(name) is not None]
    if not chosen:
        return None
    if budget != 0:
        raise ValueError(f"given.{chosen[0]}: a given controller is evaluated instead of tuned; add optimizer.budget=0 "
                         f"(optimizer.budget is {budget})")
    theta = np.array(baseline, dtype=float)
    for name in chosen:
        theta[PARAMETER_NAMES.index(name)] = number(values, name, "given")
    recorded = values.get("recorded") or {}
    if not isinstance(recorded, Mapping):
        raise ValueError(f"given.recorded: expected a mapping of metric -> value, got {recorded!r}")
    known = (*METRIC_NAMES, "J")
    for name in recorded:
        if name not in known:
            raise ValueError(f"given.recorded.{name}: not a metric (expected {', '.join(known)})")
    source = values.get("source")
    return GivenController(theta, None if source is None else str(source),
                           {name: number(recorded, name, "given.recorded") for name in recorded})
