"""The numbers the exported controller needs, computed in Python exactly as the reference kernel computes them."""

from dataclasses import dataclass

import numpy as np

from fpid.model.kernel import COMMAND_BOUND, DIVERGENCE_BOUND
from fpid.names import PARAMETER_NAMES
from fpid.problem.problem import Problem

FLOAT_MAX = float(np.finfo(np.float32).max)  # the single build's command bound: any finite float


@dataclass(frozen=True)
class ControllerConstants:
    """The tuned law of one run: parameters, scales, saturation (rudder units), times (s), rules and shaping."""

    theta: tuple  # kp0, ki0, kd0, ke (1/m), kec (s/m), ku
    output_scales: tuple  # kp, ki, kd
    u_max: float  # rudder units
    sample_time: float  # s
    filter_time: float  # s, derivative filter Tf
    filter_gain: float  # 1/s, 1 / (Tf + dt) as the kernel computes it
    derivative_kick: bool
    back_calculation: bool
    tracking_time: float  # s
    command_rate: float | None  # m/s, None: no rate limiter
    rate_step: float | None  # m, command_rate * dt as shaped_command computes it
    prefilter: float | None  # s, None: no prefilter
    prefilter_decay: float | None  # exp(-dt / T)
    prefilter_gain: float | None  # 1 - exp(-dt / T)
    input_bound: float  # m, the kernel's divergence bound on the depth for this run's final command
    command_bound: float  # rudder units, beyond it (or NaN) the unsaturated command is a fault

    def named(self) -> list[tuple[str, float, str]]:
        """(C name, value, comment) of every floating-point constant the step uses, in the header's order."""
        words = ("PROPORTIONAL_BASE", "INTEGRAL_BASE", "DERIVATIVE_BASE", "ERROR_FACTOR", "RATE_FACTOR",
                 "OUTPUT_FACTOR")
        units = (" (rudder units/m)", " (rudder units/(m s))", " (rudder units s/m)", " (1/m)", " (s/m)", "")
        rows = [(word, value, f"{name}{unit}") for word, value, name, unit in zip(words, self.theta, PARAMETER_NAMES,
                                                                                  units)]
        rows += [(f"{word}_SCALE", value, f"output_scales.{key}")
                 for word, value, key in zip(("PROPORTIONAL", "INTEGRAL", "DERIVATIVE"), self.output_scales,
                                             ("kp", "ki", "kd"))]
        rows += [("U_MAX", self.u_max, "u_max (rudder units)"),
                 ("SAMPLE_TIME", self.sample_time, "sim.dt (s)"),
                 ("FILTER_TIME", self.filter_time, "derivative_filter Tf (s)"),
                 ("FILTER_GAIN", self.filter_gain, "1 / (Tf + dt) (1/s), as the kernel computes it")]
        if self.back_calculation:
            rows.append(("TRACKING_TIME", self.tracking_time, "tracking_time Tt (s), back-calculation"))
        if self.rate_step is not None:
            rows.append(("RATE_STEP", self.rate_step, f"command_rate * dt (m per sample; {self.command_rate!r} m/s)"))
        if self.prefilter_decay is not None:
            rows.append(("PREFILTER_DECAY", self.prefilter_decay, f"exp(-dt / T), T = {self.prefilter!r} s"))
            rows.append(("PREFILTER_GAIN", self.prefilter_gain, "1 - exp(-dt / T)"))
        rows += [("INPUT_BOUND", self.input_bound, "m: |reference| or |measurement| beyond it (or NaN) is a fault"),
                 ("COMMAND_BOUND", self.command_bound, "rudder units: |raw command| beyond it (or NaN) is a fault")]
        return rows


def controller_constants(problem: Problem, theta, precision: str = "double") -> ControllerConstants:
    """The constants of theta (6,) on problem's own condition; each computed with the kernel's operations."""
    theta = np.asarray(theta, dtype=float)
    if theta.shape != (len(PARAMETER_NAMES),) or not np.all(np.isfinite(theta)):
        raise ValueError(f"theta: expected {len(PARAMETER_NAMES)} finite parameters, got {theta.tolist()}")
    s = problem.settings
    c = s.controller
    dt = float(s.sim.dt)
    filter_time = float(c.derivative_filter)
    final = float(problem.stacked.references[0][-1])  # kernel.command_scale on condition 0
    scale = abs(final) if final != 0.0 else 1.0
    rate_step = None if c.command_rate is None else c.command_rate * dt
    decay = None if c.prefilter is None else float(np.exp(-dt / c.prefilter))
    if s.sim.noise_std != 0.0:
        raise ValueError(f"sim.disturbance.noise_std = {s.sim.noise_std!r}: export the noise-free twin of the problem "
                         "(fpid.export.load_run sets it to 0); with noise the kernel's e = (r - z) - n is not the C's "
                         "r - (z + n) bit for bit")
    return ControllerConstants(
        theta=tuple(float(v) for v in theta),
        output_scales=tuple(float(v) for v in c.output_scales),
        u_max=float(c.u_max),
        sample_time=dt,
        filter_time=filter_time,
        filter_gain=1.0 / (filter_time + dt),
        derivative_kick=bool(c.derivative_kick),
        back_calculation=c.anti_windup == "back_calculation",
        tracking_time=float(c.tracking_time),
        command_rate=None if c.command_rate is None else float(c.command_rate),
        rate_step=rate_step,
        prefilter=None if c.prefilter is None else float(c.prefilter),
        prefilter_decay=decay,
        prefilter_gain=None if decay is None else 1.0 - decay,
        input_bound=DIVERGENCE_BOUND * max(1.0, scale),
        command_bound=COMMAND_BOUND if precision == "double" else FLOAT_MAX,
    )
