"""The fitness settings (eq. 7's weights, tolerances, scenarios) and the search bounds."""

from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

from fpid.model.plant import deviation_names
from fpid.names import PARAMETER_NAMES, WEIGHT_NAMES
from fpid.settings.values import choice, number, section

AGGREGATES = ("mean", "worst", "cvar")
SATURATION_MEASURES = ("samples", "soft")  # Sr as the share of samples at or above the level, or each weighted 0..1
SCENARIO_KEYS = ("step", "disturbance")  # besides the plant's deviation names
BOUND_LIMIT = 1e12  # no gain or factor of this controller is near it; its ranges and velocities stay finite


@dataclass(frozen=True)
class FitnessSettings:
    """Eq. 7 weights, tolerances (fractions), penalty factor and metric thresholds."""

    weights: dict
    overshoot_tolerance: float
    energy_tolerance: float
    saturation_tolerance: float | None
    penalty: float
    settling_band: float
    saturation_fraction: float
    settling_time_scale: float | None
    divergence_penalty: float
    scenarios: tuple = ()  # dicts of plant deviations, step (m) and disturbance amplitude, beside the run's own
    aggregate: str = "mean"
    cvar_alpha: float = 0.2  # cvar: the mean over the worst alpha share of the scenarios
    saturation_measure: str = "samples"  # the Sr of eq. 7's term, of the baseline and of the cap: samples | soft

    @classmethod
    def parse(cls, cfg: Mapping) -> "FitnessSettings":
        """Validated fitness settings from cfg['fitness']."""
        values = section(cfg, "fitness")
        weights_section = section(values, "fitness.weights")
        unknown = set(weights_section) - set(WEIGHT_NAMES)
        if unknown:
            raise ValueError(f"fitness.weights.{sorted(unknown)[0]}: unknown; expected one of {WEIGHT_NAMES}")
        weights = {name: number(weights_section, name, "fitness.weights", minimum=0.0) for name in WEIGHT_NAMES}
        saturation_tolerance = values.get("saturation_tolerance")
        scale = values.get("settling_time_scale")
        aggregate = values.get("aggregate", "mean")
        if aggregate not in AGGREGATES:
            raise ValueError(f"fitness.aggregate: expected one of {', '.join(AGGREGATES)}, got {aggregate!r}")
        alpha = number(values, "cvar_alpha", "fitness", above=0.0, default=0.2)
        if alpha > 1.0:
            raise ValueError(f"fitness.cvar_alpha: expected a share in (0, 1], got {alpha:g}")
        return cls(
            weights=weights,
            overshoot_tolerance=number(values, "overshoot_tolerance", "fitness", minimum=0.0),
            energy_tolerance=number(values, "energy_tolerance", "fitness", minimum=0.0),
            saturation_tolerance=None
            if saturation_tolerance is None
            else number(values, "saturation_tolerance", "fitness", minimum=0.0),
            penalty=number(values, "penalty", "fitness", minimum=0.0),
            settling_band=number(values, "settling_band", "fitness", above=0.0),
            saturation_fraction=number(values, "saturation_fraction", "fitness", above=0.0),
            settling_time_scale=None if scale is None else number(values, "settling_time_scale", "fitness", above=0.0),
            divergence_penalty=number(values, "divergence_penalty", "fitness", above=0.0),
            scenarios=parse_scenarios(values.get("scenarios") or [], cfg),
            aggregate=aggregate,
            cvar_alpha=alpha,
            saturation_measure=choice(values, "saturation_measure", SATURATION_MEASURES, "samples", "fitness"),
        )


def parse_scenarios(entries, cfg: Mapping) -> tuple:
    """fitness.scenarios as dicts of floats; ValueError naming fitness.scenarios[i].KEY."""
    known = (*deviation_names(section(cfg, "plant").get("den")), *SCENARIO_KEYS)
    if not isinstance(entries, (list, tuple)):
        raise ValueError(f"fitness.scenarios: expected a list of mappings, got {entries!r}")
    scenarios = []
    for index, entry in enumerate(entries):
        path = f"fitness.scenarios[{index}]"
        if not isinstance(entry, Mapping):
            raise ValueError(f"{path}: expected a mapping of {', '.join(known)}, got {entry!r}")
        unknown = [key for key in entry if key not in known]
        if unknown:
            raise ValueError(f"{path}.{unknown[0]}: unknown; expected one of {', '.join(known)}")
        scenario = {key: number(entry, key, path) for key in entry}
        if scenario.get("step", 1.0) == 0.0:
            raise ValueError(f"{path}.step: expected a non-zero depth command (m), got 0")
        if scenario.get("disturbance", 0.0) < 0.0:
            raise ValueError(f"{path}.disturbance: expected an amplitude >= 0, got {scenario['disturbance']:g}")
        for key in known[:-len(SCENARIO_KEYS)]:
            if key in scenario and scenario[key] <= -1.0:
                raise ValueError(f"{path}.{key}: expected a fraction > -1, got {scenario[key]:g}")
        scenarios.append(scenario)
    if scenarios and section(cfg, "sim").get("staircase") and any("step" in s for s in scenarios):
        raise ValueError("fitness.scenarios: a scenario's step replaces sim.step; it cannot be used with sim.staircase")
    return tuple(scenarios)


def parse_bounds(cfg: Mapping) -> np.ndarray:
    """Search bounds (6, 2) of the six parameters from cfg['bounds']; ValueError naming bounds.NAME."""
    values = section(cfg, "bounds")
    bounds = np.empty((len(PARAMETER_NAMES), 2))
    for row, name in enumerate(PARAMETER_NAMES):
        pair = values.get(name)
        if not isinstance(pair, (list, tuple)) or len(pair) != 2:
            raise ValueError(f"bounds.{name}: expected [lo, hi], got {pair!r}")
        lo = number({"lo": pair[0]}, "lo", f"bounds.{name}")
        hi = number({"hi": pair[1]}, "hi", f"bounds.{name}")
        if lo > hi:
            raise ValueError(f"bounds.{name}: lo = {lo:g} is above hi = {hi:g}")
        if max(abs(lo), abs(hi)) > BOUND_LIMIT:
            raise ValueError(f"bounds.{name}: expected bounds within +-{BOUND_LIMIT:g} (their range must stay a finite "
                             f"number), got [{lo:g}, {hi:g}]")
        bounds[row] = lo, hi
    return bounds

