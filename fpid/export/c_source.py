"""NAME.c: the step as the reference kernel's operations in its order, constants as exact hexadecimal literals."""

from string import Template

from fpid.export.c_header import STATE_FIELDS
from fpid.export.constants import ControllerConstants
from fpid.export.literals import C_TYPES, decimal, hexadecimal
from fpid.export.rules import CELLS, SET_FIELDS, CompactRules, table_text
from fpid.model.fuzzy import OUTPUTS, TERMS, UNIVERSE

SOURCE = Template("""\
/* ${prefix}.c: the tuned fuzzy PID depth controller, exported by fpid (python -m fpid.export).
${provenance}
 *
 * Build with -ffp-contract=off (GCC ignores #pragma STDC FP_CONTRACT): a fused multiply-add rounds once
 * where the reference kernel rounds twice, and the double build would no longer equal it bit for bit.
 * No dynamic allocation, no recursion, no mutable file-scope data, fixed loop counts; <math.h> for fabs only.
 *
 * Table II (rows e = NB..PB, columns ec = NB..PB, cells dKp/dKi/dKd):
${table}
 */
#include "${prefix}.h"

#include <float.h>
#include <math.h>

#if defined(__FAST_MATH__)
#error "${prefix}.c: -ffast-math reorders floating-point operations; build without it"
#endif
#if defined(__clang__)
#pragma STDC FP_CONTRACT OFF
#endif
${excess_precision}
typedef ${real} real;

${constants}

#define SLOTS 4 /* at most four distinct output sets fire in one input cell */
#define CELLS 6 /* input cells per axis between the seven set peaks */

static const real ZERO = ${zero};
static const real ONE = ${one};
static const real HALF = ${half};
static const real UNIVERSE = ${universe}; /* the fuzzy universe is [-UNIVERSE, UNIVERSE] */
static const real FLAG[2] = {${zero}, ${one}}; /* a corner or adjacency bit as the kernel's 0/1 factor */

/* Per output set NB..PB: ${set_fields}
 * (area w (c1 - c2 w), moment w (m1 + w (m2 + m3 w)); adjacent sets overlap by h - h^2 around the centre). */
static const real SETS[7][6] = {
${sets}
};

typedef struct {
    unsigned char count; /* distinct output sets fired in this cell */
    unsigned char set[SLOTS]; /* their indices NB = 0 .. PB = 6, ascending */
    unsigned char corners[SLOTS]; /* bit c: corner c (00, 10, 01, 11) of the cell fires that set */
    unsigned char adjacent[SLOTS]; /* 1: the previous slot's set is its left neighbour */
} cell;

static const cell CELL_RULES[3][CELLS][CELLS] = {
${cells}
};

static real minimum(real first, real second)
{
    return (second < first) ? second : first; /* Python's and numba's min(first, second) */
}

static real maximum(real first, real second)
{
    return (second > first) ? second : first; /* Python's and numba's max(first, second) */
}

static void left_set(real input, int *index, real *fraction)
{
    real shifted = input;
    int left;
    if (!(shifted >= -UNIVERSE)) {
        shifted = -UNIVERSE; /* max(input, -3): the same for every number; NaN also goes to -3 */
    }
    if (!(shifted <= UNIVERSE)) {
        shifted = UNIVERSE; /* min(shifted, 3) */
    }
    shifted = shifted + UNIVERSE;
    left = (int)shifted;
    if (left > (CELLS - 1)) {
        left = CELLS - 1;
    }
    *index = left;
    *fraction = shifted - (real)left;
}

static void infer(real error_input, real rate_input, real corrections[3])
{
    int row;
    int column;
    int output;
    int slot;
    real row_fraction;
    real column_fraction;
    real weight_00;
    real weight_10;
    real weight_01;
    real weight_11;
    left_set(error_input, &row, &row_fraction);
    left_set(rate_input, &column, &column_fraction);
    weight_00 = minimum(ONE - row_fraction, ONE - column_fraction);
    weight_10 = minimum(row_fraction, ONE - column_fraction);
    weight_01 = minimum(ONE - row_fraction, column_fraction);
    weight_11 = minimum(row_fraction, column_fraction);
    for (output = 0; output < 3; ++output) {
        const cell *rules = &CELL_RULES[output][row][column];
        real area = ZERO;
        real moment = ZERO;
        real previous = ZERO;
        for (slot = 0; slot < SLOTS; ++slot) {
            if (slot < (int)rules->count) {
                const real *set = SETS[rules->set[slot]];
                const unsigned int corners = rules->corners[slot];
                const real strength = maximum(maximum(FLAG[corners & 1u] * weight_00,
                                                      FLAG[(corners >> 1) & 1u] * weight_10),
                                              maximum(FLAG[(corners >> 2) & 1u] * weight_01,
                                                      FLAG[(corners >> 3) & 1u] * weight_11));
                const real shared = minimum(minimum(previous, strength), HALF) * FLAG[rules->adjacent[slot]];
                const real overlap = shared - shared * shared;
                area = area + (strength * (set[0] - set[1] * strength) - overlap);
                moment = moment + (strength * (set[2] + strength * (set[3] + set[4] * strength)) - set[5] * overlap);
                previous = strength;
            }
        }
        corrections[output] = moment / area; /* the exact centroid of the clipped, aggregated sets */
    }
}

void ${prefix}_reset(${prefix}_state *state)
{
${reset}
    state->running = 0;
    state->fault = 0;
}

void ${prefix}_init(${prefix}_state *state)
{
    ${prefix}_reset(state);
}

${real} ${prefix}_step(${prefix}_state *state, ${real} reference, ${real} measurement)
{
    real target;
    real error;
    real derivative;
    real raw;
    real u = ZERO; /* rudder neutral while a fault is latched */
    real corrections[3];
${declarations}
    if ((state->fault == 0) && (!(${fabs}(reference) <= INPUT_BOUND) || !(${fabs}(measurement) <= INPUT_BOUND))) {
        state->fault = 1; /* non-finite or beyond the kernel's divergence bound */
    }
    if (state->fault == 0) {
        if (state->running == 0) {
            state->error_previous = -measurement; /* the kernel's e_-1 = -noise_0: at rest, command 0, depth 0 */
            state->running = 1;
        }
        target = reference;
${shaping}
        error = target - measurement; /* the kernel's (target - z) - noise with zero noise: the same bits */
${jump}
        derivative = (FILTER_TIME * state->rate + error - state->error_previous) * FILTER_GAIN;
        state->rate = derivative;
        state->error_previous = error;
        infer(ERROR_FACTOR * error, RATE_FACTOR * derivative, corrections);
        state->gain_proportional = PROPORTIONAL_BASE + corrections[0] * OUTPUT_FACTOR * PROPORTIONAL_SCALE;
        state->gain_integral = INTEGRAL_BASE + corrections[1] * OUTPUT_FACTOR * INTEGRAL_SCALE;
        state->gain_derivative = DERIVATIVE_BASE + corrections[2] * OUTPUT_FACTOR * DERIVATIVE_SCALE;
        raw = state->gain_proportional * error + state->gain_integral * state->integral
            + state->gain_derivative * derivative;
        if (!(${fabs}(raw) <= COMMAND_BOUND)) {
            state->fault = 1; /* the kernel stops a simulation here (divergence) */
        } else {
            u = raw;
            if (-U_MAX > u) {
                u = -U_MAX; /* max(raw, -u_max) */
            }
            if (U_MAX < u) {
                u = U_MAX; /* min(., u_max) */
            }
${integrate}
        }
    }
    return u;
}
""")

EXCESS_PRECISION = """\
#if !defined({upper}_ALLOW_EXCESS_PRECISION) && (!defined(FLT_EVAL_METHOD) || \\
    ((FLT_EVAL_METHOD != 0) && (FLT_EVAL_METHOD != 16))) /* 16: only _Float16 is widened (GCC, AVX512-FP16) */
#error "{prefix}.c: this target evaluates double in extra precision (x87?); build with SSE2 (-mfpmath=sse) for \\
the bit-identical double, or define {upper}_ALLOW_EXCESS_PRECISION"
#endif
"""

RATE_LIMITER = """\
        change = target - state->limited; /* rate limiter (fpid.problem.conditions.shaped_command) */
        if (-RATE_STEP > change) {
            change = -RATE_STEP; /* max(change, -limit) */
        }
        if (RATE_STEP < change) {
            change = RATE_STEP; /* min(change, limit) */
        }
        state->limited = state->limited + change;
        target = state->limited;"""

PREFILTER = """\
        delayed = state->filtered; /* first-order prefilter, one sample late as in shaped_command */
        state->filtered = PREFILTER_DECAY * state->filtered + PREFILTER_GAIN * target;
        target = delayed;"""

CONDITIONAL = """\
            if (!((${fabs}(raw) >= U_MAX) && ((error * raw) > ZERO))) {
                state->integral = state->integral + error * SAMPLE_TIME; /* held while saturated and e pushes on */
            }"""

BACK_CALCULATION = """\
            if (state->gain_integral != ZERO) { /* back-calculation: Ki I follows (u - raw) / Tt */
                state->integral = (state->integral + error * SAMPLE_TIME)
                                + ((u - raw) * SAMPLE_TIME) / (state->gain_integral * TRACKING_TIME);
            } else {
                state->integral = state->integral + error * SAMPLE_TIME;
            }"""


def constant_lines(constants: ControllerConstants, precision: str) -> str:
    """`static const real NAME = literal; /* name = decimal */` for every constant."""
    return "\n".join(f"static const real {name} = {hexadecimal(value, precision)}; /* {comment} = "
                     f"{decimal(value, precision)} */" for name, value, comment in constants.named())


def set_lines(rules: CompactRules, precision: str) -> str:
    """The seven rows of SETS."""
    rows = []
    for k, term in enumerate(TERMS):
        values = ", ".join(hexadecimal(v, precision) for v in rules.set_constants[k])
        rows.append(f"    {{{values}}}, /* {term} */")
    return "\n".join(rows)


def cell_lines(rules: CompactRules) -> str:
    """The 3 x 6 x 6 cells of CELL_RULES, one line each, commented with the sets they fire."""
    def row(values):
        return "{" + ", ".join(str(int(v)) for v in values) + "}"

    blocks = []
    for o, name in enumerate(OUTPUTS):
        lines = []
        for i in range(CELLS):
            cells = []
            for j in range(CELLS):
                fired = ", ".join(TERMS[k] for k in rules.set_index[o, i, j, :rules.count[o, i, j]])
                cells.append(f"            {{{int(rules.count[o, i, j])}, {row(rules.set_index[o, i, j])}, "
                             f"{row(rules.corner_mask[o, i, j])}, {row(rules.adjacent[o, i, j])}}}, "
                             f"/* ec cell {j}: {fired} */")
            lines.append(f"        {{ /* e cell {i} */\n" + "\n".join(cells) + "\n        },")
        blocks.append(f"    {{ /* {name} */\n" + "\n".join(lines) + "\n    },")
    return "\n".join(blocks)


def source(prefix: str, constants: ControllerConstants, rules: CompactRules, precision: str, provenance: str) -> str:
    """The text of NAME.c for these constants and rules."""
    fabs = "fabs" if precision == "double" else "fabsf"
    declarations, shaping = [], []
    if constants.rate_step is not None:
        declarations.append("    real change;")
        shaping.append(RATE_LIMITER)
    if constants.prefilter_decay is not None:
        declarations.append("    real delayed;")
        shaping.append(PREFILTER)
    if constants.derivative_kick:
        jump = "        /* derivative_kick = true: a command step kicks de/dt, as Simulink's PID block on e */"
    else:
        declarations.append("    real jump;")
        shaping.append("        jump = target - state->command_previous; /* kept out of e_k-1: no derivative kick */\n"
                       "        state->command_previous = target;")
        jump = ("        if (jump != ZERO) {\n            state->error_previous = state->error_previous + jump;\n"
                "        }")
    integrate = Template(BACK_CALCULATION if constants.back_calculation else CONDITIONAL).substitute(fabs=fabs)
    reset = "\n".join(f"    state->{name} = ZERO;" for name, _ in STATE_FIELDS)
    return SOURCE.substitute(
        prefix=prefix, real=C_TYPES[precision], fabs=fabs, provenance=provenance,
        table="\n".join(f" *   {line.rstrip()}" for line in table_text()),
        excess_precision=EXCESS_PRECISION.format(prefix=prefix, upper=prefix.upper()) if precision == "double" else "",
        constants=constant_lines(constants, precision), zero=hexadecimal(0.0, precision),
        one=hexadecimal(1.0, precision), half=hexadecimal(0.5, precision), universe=hexadecimal(UNIVERSE, precision),
        set_fields=", ".join(SET_FIELDS), sets=set_lines(rules, precision), cells=cell_lines(rules),
        reset=reset, declarations="\n".join(declarations),
        shaping="\n".join(shaping) or "        /* no command shaping */",
        jump=jump, integrate=integrate,
    )
