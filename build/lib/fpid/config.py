"""Typed, validated settings built from a composed config; every error names its key."""

import math
import os
from collections.abc import Mapping
from dataclasses import dataclass, field

import numpy as np
from omegaconf import DictConfig, OmegaConf

from fpid.plant import check_transfer_function, deviate

PARAMETER_NAMES = ("kp0", "ki0", "kd0", "ke", "kec", "ku")
SETTLING_SHARE = 0.2  # the final command must hold over at least this share of the simulation
WEIGHT_NAMES = ("itae", "energy", "overshoot", "settling_time", "saturation")
ANTI_WINDUP = ("conditional", "back_calculation")
AGGREGATES = ("mean", "worst", "cvar")
SCENARIO_KEYS = ("step", "disturbance")  # besides the plant's deviation names


RENAMED = (  # old key (or prefix) -> where it lives now; an old override fails with this line
    ("pso.bounds.", "bounds."),
    ("pso.iterations", "optimizer.budget (closed-loop evaluations: swarm_size x (iterations + 1))"),
    ("pso.selection", "optimizer.constraints"),
    ("pso.", "optimizer."),
    ("pso", "optimizer (optimizer=pso)"),
)


def split_override(text) -> tuple[str, str]:
    """(key, value) of a command-line override, its + / ~ prefix dropped; value '' when it has none."""
    key, _, value = str(text).lstrip("+~").partition("=")
    return key, value


def renamed_key(overrides) -> str | None:
    """A line naming the new key of the first override that uses an old one, or None."""
    for text in overrides:
        key, _ = split_override(text)
        for old, new in RENAMED:
            if old.endswith(".") and key.startswith(old):
                moved = new + key[len(old):] if new.endswith(".") else new
                return f"{key}: moved to {moved}" + (" (with optimizer=pso)" if old == "pso." else "")
            if key == old:
                return f"{key}: moved to {new}"
    return None


def _plain(cfg) -> dict:
    """A plain nested dict from a DictConfig or a mapping."""
    if isinstance(cfg, DictConfig):
        return OmegaConf.to_container(cfg, resolve=True)
    if not isinstance(cfg, Mapping):
        raise ValueError(f"config: expected a mapping, got {type(cfg).__name__}")
    return dict(cfg)


def _section(cfg: Mapping, key: str) -> Mapping:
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


@dataclass(frozen=True)
class PlantSettings:
    """Transfer function coefficients (highest power first) after deviation."""

    num: tuple
    den: tuple
    deviation: dict

    @classmethod
    def parse(cls, cfg: Mapping) -> "PlantSettings":
        """Validated plant settings from cfg['plant']."""
        section = _section(cfg, "plant")
        num, den = check_transfer_function(section.get("num"), section.get("den"))
        deviation = dict(section.get("deviation") or {})
        num, den = deviate(num, den, deviation)
        return cls(tuple(num), tuple(den), deviation)


@dataclass(frozen=True)
class ControllerSettings:
    """Fuzzy PID law: base point, output scales, saturation (rudder units), filter (s), command shaping, anti-windup."""

    baseline: np.ndarray
    output_scales: np.ndarray
    u_max: float
    derivative_filter: float
    derivative_kick: bool
    command_rate: float | None = None  # m/s, rate limit on the depth command; None: off
    prefilter: float | None = None  # s, first-order reference prefilter time constant; None: off
    anti_windup: str = "conditional"
    tracking_time: float = 1.0  # s, back-calculation tracking time

    @classmethod
    def parse(cls, cfg: Mapping) -> "ControllerSettings":
        """Validated controller settings from cfg['controller']."""
        section = _section(cfg, "controller")
        baseline = np.array([number(section, name, "controller") for name in PARAMETER_NAMES])
        scales_section = _section(section, "controller.output_scales")
        scales = np.array([number(scales_section, k, "controller.output_scales") for k in ("kp", "ki", "kd")])
        anti_windup = section.get("anti_windup", "conditional")
        if anti_windup not in ANTI_WINDUP:
            raise ValueError(f"controller.anti_windup: expected one of {', '.join(ANTI_WINDUP)}, got {anti_windup!r}")
        optional = {key: None if section.get(key) is None else number(section, key, "controller", above=0.0)
                    for key in ("command_rate", "prefilter")}
        return cls(
            baseline=baseline,
            output_scales=scales,
            u_max=number(section, "u_max", "controller", above=0.0),
            derivative_filter=number(section, "derivative_filter", "controller", minimum=0.0),
            derivative_kick=bool(section.get("derivative_kick", False)),
            anti_windup=anti_windup,
            tracking_time=number(section, "tracking_time", "controller", above=0.0, default=1.0),
            **optional,
        )


@dataclass(frozen=True)
class SimSettings:
    """Time grid (s), depth command (m), staircase, input disturbance and sensor noise."""

    dt: float
    duration: float
    step: float
    step_time: float = 0.0
    staircase: tuple = ()
    disturbance_amplitude: float = 0.0
    disturbance_frequency: float = 0.0
    noise_std: float = 0.0

    @property
    def samples(self) -> int:
        """Number of samples t = 0, dt, ..., duration."""
        return int(round(self.duration / self.dt)) + 1

    @classmethod
    def parse(cls, cfg: Mapping) -> "SimSettings":
        """Validated simulation settings from cfg['sim']."""
        section = _section(cfg, "sim")
        dt = number(section, "dt", "sim", above=0.0)
        duration = number(section, "duration", "sim", above=0.0)
        if duration < dt:
            raise ValueError(f"sim.duration: expected at least sim.dt = {dt:g} s, got {duration:g}")
        step = number(section, "step", "sim")
        if step == 0.0:
            raise ValueError("sim.step: expected a non-zero depth command (m), got 0")
        step_time = number(section, "step_time", "sim", minimum=0.0, default=0.0)
        staircase = []
        for index, stage in enumerate(section.get("staircase") or []):
            if not isinstance(stage, (list, tuple)) or len(stage) != 2:
                raise ValueError(f"sim.staircase[{index}]: expected [time_s, depth_m], got {stage!r}")
            time = number({"t": stage[0]}, "t", f"sim.staircase[{index}]", minimum=0.0)
            depth = number({"d": stage[1]}, "d", f"sim.staircase[{index}]")
            staircase.append((time, depth))
        staircase.sort()
        if staircase and staircase[-1][1] == 0.0:
            raise ValueError("sim.staircase: the final depth must be non-zero")
        last_change = staircase[-1][0] if staircase else step_time
        if duration - last_change < SETTLING_SHARE * duration:
            key = "sim.staircase" if staircase else "sim.step_time"
            raise ValueError(f"{key}: the last command change at {last_change:g} s leaves {duration - last_change:g} s "
                             f"of the {duration:g} s simulation to settle; give the final command at least the last "
                             f"fifth (sim.duration >= {last_change / (1 - SETTLING_SHARE):g} s)")
        if staircase and step_time != 0.0:
            raise ValueError("sim.step_time: a staircase gives its own times; set sim.step_time=0 with sim.staircase")
        disturbance = dict(section.get("disturbance") or {})
        return cls(
            dt=dt,
            duration=duration,
            step=step,
            step_time=step_time,
            staircase=tuple(staircase),
            disturbance_amplitude=number(disturbance, "amplitude", "sim.disturbance", minimum=0.0, default=0.0),
            disturbance_frequency=number(disturbance, "frequency", "sim.disturbance", minimum=0.0, default=0.0),
            noise_std=number(disturbance, "noise_std", "sim.disturbance", minimum=0.0, default=0.0),
        )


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

    @classmethod
    def parse(cls, cfg: Mapping) -> "FitnessSettings":
        """Validated fitness settings from cfg['fitness']."""
        section = _section(cfg, "fitness")
        weights_section = _section(section, "fitness.weights")
        unknown = set(weights_section) - set(WEIGHT_NAMES)
        if unknown:
            raise ValueError(f"fitness.weights.{sorted(unknown)[0]}: unknown; expected one of {WEIGHT_NAMES}")
        weights = {name: number(weights_section, name, "fitness.weights", minimum=0.0) for name in WEIGHT_NAMES}
        saturation_tolerance = section.get("saturation_tolerance")
        scale = section.get("settling_time_scale")
        aggregate = section.get("aggregate", "mean")
        if aggregate not in AGGREGATES:
            raise ValueError(f"fitness.aggregate: expected one of {', '.join(AGGREGATES)}, got {aggregate!r}")
        alpha = number(section, "cvar_alpha", "fitness", above=0.0, default=0.2)
        if alpha > 1.0:
            raise ValueError(f"fitness.cvar_alpha: expected a share in (0, 1], got {alpha:g}")
        return cls(
            weights=weights,
            overshoot_tolerance=number(section, "overshoot_tolerance", "fitness", minimum=0.0),
            energy_tolerance=number(section, "energy_tolerance", "fitness", minimum=0.0),
            saturation_tolerance=None
            if saturation_tolerance is None
            else number(section, "saturation_tolerance", "fitness", minimum=0.0),
            penalty=number(section, "penalty", "fitness", minimum=0.0),
            settling_band=number(section, "settling_band", "fitness", above=0.0),
            saturation_fraction=number(section, "saturation_fraction", "fitness", above=0.0),
            settling_time_scale=None if scale is None else number(section, "settling_time_scale", "fitness", above=0.0),
            divergence_penalty=number(section, "divergence_penalty", "fitness", above=0.0),
            scenarios=parse_scenarios(section.get("scenarios") or [], cfg),
            aggregate=aggregate,
            cvar_alpha=alpha,
        )


def parse_scenarios(entries, cfg: Mapping) -> tuple:
    """fitness.scenarios as dicts of floats; ValueError naming fitness.scenarios[i].KEY."""
    from fpid.plant import deviation_names

    known = (*deviation_names(_section(cfg, "plant").get("den")), *SCENARIO_KEYS)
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
    if scenarios and _section(cfg, "sim").get("staircase") and any("step" in s for s in scenarios):
        raise ValueError("fitness.scenarios: a scenario's step replaces sim.step; it cannot be used with sim.staircase")
    return tuple(scenarios)


def parse_bounds(cfg: Mapping) -> np.ndarray:
    """Search bounds (6, 2) of the six parameters from cfg['bounds']; ValueError naming bounds.NAME."""
    section = _section(cfg, "bounds")
    bounds = np.empty((len(PARAMETER_NAMES), 2))
    for row, name in enumerate(PARAMETER_NAMES):
        pair = section.get(name)
        if not isinstance(pair, (list, tuple)) or len(pair) != 2:
            raise ValueError(f"bounds.{name}: expected [lo, hi], got {pair!r}")
        lo = number({"lo": pair[0]}, "lo", f"bounds.{name}")
        hi = number({"hi": pair[1]}, "hi", f"bounds.{name}")
        if lo > hi:
            raise ValueError(f"bounds.{name}: lo = {lo:g} is above hi = {hi:g}")
        bounds[row] = lo, hi
    return bounds


@dataclass(frozen=True)
class OptimizerSettings:
    """Which optimizer, its budget (closed-loop evaluations), its constraint rule and its own options."""

    name: str
    budget: int
    constraints: str
    options: object

    @classmethod
    def parse(cls, cfg: Mapping) -> "OptimizerSettings":
        """Validated optimizer settings from cfg['optimizer']."""
        from fpid.optimizers.options import CONSTRAINT_RULES, FEASIBILITY_FIRST, PARSERS, _choice

        section = _section(cfg, "optimizer")
        name = _choice(section, "name", tuple(PARSERS), "pso")
        constraints = _choice(section, "constraints", CONSTRAINT_RULES, "penalty")
        if constraints == "feasibility_first" and name not in FEASIBILITY_FIRST:
            raise ValueError(f"optimizer.constraints: {name} supports only penalty "
                             f"(feasibility_first: {', '.join(FEASIBILITY_FIRST)})")
        budget = number(section, "budget", "optimizer", minimum=1, integer=True)
        return cls(name, budget, constraints, PARSERS[name](section))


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

    @classmethod
    def parse(cls, cfg) -> "Settings":
        """Validate a composed config (DictConfig or mapping); raises ValueError naming the key."""
        if isinstance(cfg, Settings):
            return cfg
        cfg = _plain(cfg)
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
        return settings
