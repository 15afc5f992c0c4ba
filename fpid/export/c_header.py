"""NAME.h: the state struct, the three calls and the sample time (s) and saturation (rudder units) as macros."""

from string import Template

from fpid.export.constants import ControllerConstants
from fpid.export.literals import C_TYPES, hexadecimal

# (field, comment): the state struct, in order; fpid.export.verify mirrors it with ctypes
STATE_FIELDS = (
    ("integral", "m s: the integral of the error"),
    ("rate", "m/s: the filtered error rate ec of the last step"),
    ("error_previous", "m: the last error (plus any later command jump, when the kick is kept out)"),
    ("command_previous", "m: the last shaped command"),
    ("limited", "m: the rate limiter's output"),
    ("filtered", "m: the prefilter's state"),
    ("gain_proportional", "Kp of the last step (telemetry)"),
    ("gain_integral", "Ki of the last step (telemetry)"),
    ("gain_derivative", "Kd of the last step (telemetry)"),
)

HEADER = Template("""\
/* ${prefix}.h: the tuned fuzzy PID depth controller, exported by fpid (python -m fpid.export).
${provenance}
 */
#ifndef ${guard}
#define ${guard}

#define ${upper}_SAMPLE_TIME (${sample_time}) /* s: call ${prefix}_step once per sample, exactly this far apart */
#define ${upper}_U_MAX (${u_max}) /* rudder units: |u| never exceeds this */

typedef struct {
${fields}
    int running; /* 0 until the first step after init or reset */
    int fault; /* 1 after a non-finite or out-of-range input or command: u = 0 until ${prefix}_reset */
} ${prefix}_state;

/* Set every field of a state before its first use. */
void ${prefix}_init(${prefix}_state *state);

/* Back to rest (command 0, depth 0, zero integral, no fault), e.g. after a fault or a mode change. */
void ${prefix}_reset(${prefix}_state *state);

/* One control step: reference depth command (m), measured depth (m) -> rudder command u (rudder units). */
${real} ${prefix}_step(${prefix}_state *state, ${real} reference, ${real} measurement);

#endif /* ${guard} */
""")


def header(prefix: str, constants: ControllerConstants, precision: str, provenance: str) -> str:
    """The text of NAME.h."""
    real = C_TYPES[precision]
    fields = "\n".join(f"    {real} {name}; /* {comment} */" for name, comment in STATE_FIELDS)
    return HEADER.substitute(prefix=prefix, upper=prefix.upper(), guard=f"{prefix.upper()}_H", real=real,
                             fields=fields, provenance=provenance,
                             sample_time=hexadecimal(constants.sample_time, precision),
                             u_max=hexadecimal(constants.u_max, precision))
