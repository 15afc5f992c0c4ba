"""README.md for the integrator: interface, units (m, rudder units, s), signs, saturation, timer use, assumptions."""

from string import Template

from fpid.export.constants import ControllerConstants
from fpid.export.literals import C_TYPES

README = Template("""\
# ${prefix}: the tuned fuzzy PID depth controller in C99

Exported by `python -m fpid.export` from a finished fpid run. ${precision_line}

${provenance}

## Files

| file | what |
| --- | --- |
| `${prefix}.h`, `${prefix}.c` | the controller: a state struct, `${prefix}_init`, `${prefix}_reset`, `${prefix}_step` |
| `test_vectors.csv` | k, t (s), reference (m), measurement (m), the reference kernel's u (rudder units): \
all ${samples} samples of the run's simulation, each value written so that it reads back exactly |
| `main.c` | the harness: replays the vectors through `${prefix}_step`, exits 1 on the first mismatch, naming \
the sample |
| `Makefile` | `make check` (build and run the harness), `make lib${prefix}.so`, `make ${prefix}.o`, `make sanitize`, \
`make valgrind` |

`make check` ${check_line}

## Building

C99, no dynamic allocation, no recursion, no mutable file-scope data, fixed loop counts, `<math.h>` only for
`${fabs}` (a compiler builtin: nothing to link). It compiles warning-free with
`cc -std=c99 -Wall -Wextra -Wpedantic -Werror -O2 -ffp-contract=off`.

**Keep `-ffp-contract=off`** (GCC; clang honours the `#pragma STDC FP_CONTRACT OFF` in the source too). A fused
multiply-add rounds once where the reference kernel rounds twice; with contraction the controller is still
correct, but no longer the same bits as the loop it was tuned in. Never build it with `-ffast-math` (the
source refuses). The double build also refuses a target that evaluates double in extra precision (x87,
`FLT_EVAL_METHOD != 0`) unless `${upper}_ALLOW_EXCESS_PRECISION` is defined.

## Interface

```c
${prefix}_state state;                 /* all the controller's memory: one per controller instance */
${prefix}_init(&state);                /* once, before the first step */
${real} u = ${prefix}_step(&state, reference_m, measured_depth_m);   /* once per sample */
${prefix}_reset(&state);               /* back to rest: after a fault, or when the loop is re-engaged */
```

- **Sample time**: `${upper}_SAMPLE_TIME` = ${sample_time} s (${rate_hz} Hz). The gains, the derivative filter, the
  integral and the command shaping are all discretised at this step: call `${prefix}_step` exactly once per
  sample, at this rate. Another rate needs another export (another run with `sim.dt`).
- **Units**: reference and measurement in metres of depth; u in the plant model's rudder units (the input of
  the paper's eq. 4 transfer function), |u| <= `${upper}_U_MAX` = ${u_max} rudder units. Map rudder units to
  your actuator's command at the boundary (a servo angle, a PWM width), outside this code.
- **Signs**: e = reference - measurement. Depth and the command share one sign convention (the model's z),
  and a sustained positive u makes z grow (the plant's gain is positive). If your sensor or
  your rudder is signed the other way, negate at the boundary, not inside the controller.
- **Timing**: u_k is computed from the depth sampled at t_k and held until t_k+1, as in the simulation
  (which assumes no computation delay: apply u as soon as the step returns).

## What the step does

${behaviour}

**Faults.** A non-finite input, an input beyond ${input_bound} m (the reference kernel's divergence bound
for this run), or an unsaturated command that is non-finite or beyond ${command_bound} sets `state.fault = 1`;
the step then returns 0 (rudder neutral) until `${prefix}_reset`. In the tuned loop none of these happens.

## Calling it from a 1 kHz timer interrupt

```c
#include "${prefix}.h"

static ${prefix}_state controller;  /* the caller owns the state; the library has none */
static volatile ${real} depth_command_m;  /* written by the mission layer */

void control_start(void)
{
    ${prefix}_init(&controller);
    /* configure the timer for ${rate_hz} Hz (${upper}_SAMPLE_TIME), then enable its interrupt */
}

void TIMER_IRQHandler(void)  /* your vector's name */
{
    ${real} depth_m;
    ${real} u;
    timer_clear_flag();
    depth_m = depth_sensor_read_m();  /* your calibrated, filtered depth */
    u = ${prefix}_step(&controller, depth_command_m, depth_m);
    rudder_write(u);  /* rudder units -> your actuator */
    if (controller.fault) {
        raise_alarm();  /* u is 0 until ${prefix}_reset */
    }
}
```

Estimated on a 100 MHz Cortex-M4 (fpid's paper controller, cross-compiled and counted instruction by
instruction under qemu; `python -m fpid.export.cost DIR` measures an export): about 10 us per step in single
precision (FPv4-SP hardware), about 150 to 170 us in double (software floating point: the M4 has no double
FPU). Both fit the 1 ms period; single leaves 99 % of it. It is reentrant (no static data); two controllers need two
states. Do not call it on the same state from two contexts at once.

## Assumptions

- **The sensor filter is yours.** The controller differentiates the measurement (through a first-order
  filter of ${filter_time} s); it does not smooth, reject outliers or check the sensor. The measurement you pass
  includes whatever noise your sensor has.
- With noise the exported step and the kernel differ by rounding only: the kernel computes the error as
  (command - depth) - noise, the C as command - (depth + noise) with the noisy reading. The double build is bit
  for bit the kernel for a noise-free measurement, which is how the test vectors were made; with noise it
  stays within rounding of it (fpid's tests: 0.01 m of noise, |du| below 1e-9 rudder units over the run).
- The plant is the run's model; the controller has no model inside it and does not know if the vehicle
  differs. The metrics below are the simulation's, not a guarantee on the vehicle.
- The controller starts at rest, as the simulation did: command 0 m, depth 0 m, zero integral. The model
  is linearised about an operating point, so engage the loop in deviations from the depth where you engage
  it: pass reference - z0 and measurement - z0 (z0 the depth at engagement).${start_note}

## The run's closed loop (reference kernel, double)

${metrics}
""")


def behaviour(constants: ControllerConstants) -> str:
    """What the step computes, in the order it computes it, for this run's settings."""
    lines = ["On the first step after init or reset the previous error is taken as -measurement (command 0, at "
             "rest), as in the kernel, so the first reading does not kick the derivative.", ""]
    if constants.command_rate is not None:
        lines.append(f"1. Rate-limits the reference to {constants.command_rate:g} m/s "
                     f"(at most {constants.rate_step!r} m per sample), as Simulink's Rate Limiter.")
    if constants.prefilter is not None:
        lines.append(f"{len(lines) - 1}. Prefilters it with 1/({constants.prefilter:g} s + 1), sampled exactly "
                     "(zero-order hold); its output lags one sample.")
    lines.append(f"{len(lines) - 1}. e = command - measurement; ec = the filtered de/dt, "
                 f"(Tf ec_k-1 + e_k - e_k-1) / (Tf + dt), Tf = {constants.filter_time:g} s. " +
                 ("A command step kicks ec, as Simulink's PID block on e." if constants.derivative_kick else
                  "A command change is kept out of e_k-1, so command steps do not kick ec."))
    lines.append(f"{len(lines) - 1}. The fuzzy layer (Mamdani, seven triangular sets on [-3, 3], the paper's Table II, "
                 "min/max, exact centroid in closed form) maps Ke e and Kec ec to corrections dK in [-3, 3]; "
                 "K = K0 + dK Ku s for Kp, Ki, Kd (the values of the last step are in `state.gain_*`).")
    lines.append(f"{len(lines) - 1}. u = Kp e + Ki integral + Kd ec, saturated to +-{constants.u_max:g} rudder units.")
    if constants.back_calculation:
        lines.append(f"{len(lines) - 1}. Anti-windup by back-calculation: integral += e dt + (u - raw) dt / (Ki Tt), "
                     f"Tt = {constants.tracking_time:g} s (plain e dt when Ki = 0): while saturated, the integral "
                     "term is pulled back towards the limit.")
    else:
        lines.append(f"{len(lines) - 1}. Anti-windup by conditional integration: integral += e dt, except while "
                     "|raw| >= u_max and e has the sign of raw (saturated and pushing further): then it holds.")
    return "\n".join(lines)


def readme(prefix: str, constants: ControllerConstants, precision: str, provenance: dict, samples: int,
           metrics: dict, tolerance: float) -> str:
    """The text of README.md."""
    if precision == "double":
        precision_line = "Double precision: bit for bit the reference kernel the controller was tuned in."
        check_line = "compares every u bit for bit with the reference kernel's."
    else:
        precision_line = ("Single precision (float), for an FPU without double (Cortex-M4F): the same operations in "
                          "float; within the tolerance of the double reference kernel, not bit for bit.")
        check_line = (f"checks every u within {tolerance:g} rudder units of the double reference kernel's (the harness "
                      "prints the largest difference).")
    table = "\n".join(f"| {name} | {value:.6g} |" for name, value in metrics.items())
    return README.substitute(
        prefix=prefix, upper=prefix.upper(), real=C_TYPES[precision], precision_line=precision_line,
        provenance="\n".join(f"- {key}: {value}" for key, value in provenance.items()), samples=samples,
        check_line=check_line, fabs="fabs" if precision == "double" else "fabsf",
        sample_time=f"{constants.sample_time:g}", rate_hz=f"{1.0 / constants.sample_time:g}",
        u_max=f"{constants.u_max:g}", behaviour=behaviour(constants), input_bound=f"{constants.input_bound:g}",
        command_bound=f"{constants.command_bound:g}", filter_time=f"{constants.filter_time:g}",
        start_note="" if constants.command_rate is None and constants.derivative_kick else
        " Passing absolute depths instead would make the first steps see the whole depth as a command change"
        + (" (the rate limiter ramps it from 0 m)" if constants.command_rate is not None else "") + ".",
        metrics="| metric | value |\n| --- | --- |\n" + table)
