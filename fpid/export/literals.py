"""Floating-point constants as exact C99 hexadecimal literals (decimal in comments), double or single."""

import math

import numpy as np

PRECISIONS = ("double", "single")
C_TYPES = {"double": "double", "single": "float"}
SUFFIXES = {"double": "", "single": "f"}


def check_precision(precision: str) -> str:
    """precision itself; ValueError naming the choices otherwise."""
    if precision not in PRECISIONS:
        raise ValueError(f"--precision: expected one of {', '.join(PRECISIONS)}, got {precision!r}")
    return precision


def rounded(value, precision: str) -> float:
    """value as the C type holds it: the double itself, or rounded to the nearest float (binary32)."""
    value = float(value)
    if not math.isfinite(value):
        raise ValueError(f"constant {value!r}: a C literal must be finite")
    if check_precision(precision) == "single":
        single = np.float32(value)
        if not np.isfinite(single):
            raise ValueError(f"constant {value!r}: outside the float range")
        if single == 0.0 and value != 0.0:
            raise ValueError(f"constant {value!r}: underflows to 0 in float")
        return float(single)
    return value


def hexadecimal(value, precision: str) -> str:
    """The exact C99 literal of value: a hexadecimal float (f suffix in single precision), e.g. 0x1.2cp+8."""
    exact = rounded(value, precision)
    sign, text = ("-", exact.hex()[1:]) if math.copysign(1.0, exact) < 0 else ("", exact.hex())
    mantissa, exponent = text.split("p")
    mantissa = mantissa.rstrip("0").rstrip(".")  # 0x1.2c00p+8 -> 0x1.2cp+8, 0x1.000p+0 -> 0x1p+0
    return f"{sign}{mantissa}p{exponent}{SUFFIXES[precision]}"


def decimal(value, precision: str) -> str:
    """The shortest decimal that reads back as the same number in that precision (for comments)."""
    exact = rounded(value, precision)
    return repr(exact) if precision == "double" else str(np.float32(exact))


def parse_hexadecimal(text: str) -> float:
    """A literal written by `hexadecimal` read back as a Python float (exactly)."""
    return float.fromhex(text.rstrip("f"))
