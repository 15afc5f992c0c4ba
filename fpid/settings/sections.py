"""The plant, controller and simulation settings: typed, frozen, validated, every error naming its key."""

from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

from fpid.model.plant import check_transfer_function, deviate
from fpid.names import PARAMETER_NAMES
from fpid.settings.values import boolean, number, section

SETTLING_SHARE = 0.2  # the final command must hold over at least this share of the simulation
ANTI_WINDUP = ("conditional", "back_calculation")


@dataclass(frozen=True)
class PlantSettings:
    """Transfer function coefficients (highest power first) after deviation."""

    num: tuple
    den: tuple
    deviation: dict

    @classmethod
    def parse(cls, cfg: Mapping) -> "PlantSettings":
        """Validated plant settings from cfg['plant']."""
        values = section(cfg, "plant")
        num, den = check_transfer_function(values.get("num"), values.get("den"))
        deviation = dict(values.get("deviation") or {})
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
        values = section(cfg, "controller")
        baseline = np.array([number(values, name, "controller") for name in PARAMETER_NAMES])
        scales_section = section(values, "controller.output_scales")
        scales = np.array([number(scales_section, k, "controller.output_scales") for k in ("kp", "ki", "kd")])
        anti_windup = values.get("anti_windup", "conditional")
        if anti_windup not in ANTI_WINDUP:
            raise ValueError(f"controller.anti_windup: expected one of {', '.join(ANTI_WINDUP)}, got {anti_windup!r}")
        optional = {key: None if values.get(key) is None else number(values, key, "controller", above=0.0)
                    for key in ("command_rate", "prefilter")}
        return cls(
            baseline=baseline,
            output_scales=scales,
            u_max=number(values, "u_max", "controller", above=0.0),
            derivative_filter=number(values, "derivative_filter", "controller", minimum=0.0),
            derivative_kick=boolean(values, "derivative_kick", "controller", False),
            anti_windup=anti_windup,
            tracking_time=number(values, "tracking_time", "controller", above=0.0, default=1.0),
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
        values = section(cfg, "sim")
        dt = number(values, "dt", "sim", above=0.0)
        duration = number(values, "duration", "sim", above=0.0)
        if duration < dt:
            raise ValueError(f"sim.duration: expected at least sim.dt = {dt:g} s, got {duration:g}")
        step = number(values, "step", "sim")
        if step == 0.0:
            raise ValueError("sim.step: expected a non-zero depth command (m), got 0")
        step_time = number(values, "step_time", "sim", minimum=0.0, default=0.0)
        staircase = []
        for index, stage in enumerate(values.get("staircase") or []):
            if not isinstance(stage, (list, tuple)) or len(stage) != 2:
                raise ValueError(f"sim.staircase[{index}]: expected [time_s, depth_m], got {stage!r}")
            time = number({"t": stage[0]}, "t", f"sim.staircase[{index}]", minimum=0.0)
            depth = number({"d": stage[1]}, "d", f"sim.staircase[{index}]")
            if staircase and time <= staircase[-1][0]:
                raise ValueError(f"sim.staircase[{index}]: its time {time:g} s must come after the stage before it "
                                 f"({staircase[-1][0]:g} s); list the stages in order, each time once")
            staircase.append((time, depth))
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
        disturbance = dict(values.get("disturbance") or {})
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


