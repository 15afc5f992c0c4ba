"""main.c (replays test_vectors.csv through NAME_step), the Makefile, and the test vectors themselves."""

from pathlib import Path
from string import Template

import numpy as np
import pandas as pd

from fpid.export.literals import C_TYPES, hexadecimal

VECTOR_COLUMNS = ("k", "t", "reference", "measurement", "u")  # t (s), reference and measurement (m), u (rudder units)

MAIN = Template("""\
/* main.c: replays the test vectors through ${prefix}_step; exit status 1 on the first mismatch, naming its row.
 * ${rule}
 * Usage: ./harness [test_vectors.csv]
 */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "${prefix}.h"

#define LINE_LENGTH 512
#define TOLERANCE (${tolerance}) /* rudder units; 0: bit for bit */

static int parse(const char *line, long *sample, double values[4])
{
    char *end = NULL;
    const char *cursor = line;
    int column;
    *sample = strtol(cursor, &end, 10);
    if (end == cursor || *end != ',') {
        return 0;
    }
    for (column = 0; column < 4; ++column) {
        cursor = end + 1;
        values[column] = strtod(cursor, &end);
        if (end == cursor || (column < 3 && *end != ',')) {
            return 0;
        }
    }
    return 1;
}

static int matches(${real} produced, double expected, double *deviation)
{
    const double difference = fabs((double)produced - expected);
    if (difference > *deviation) {
        *deviation = difference;
    }
    if (TOLERANCE == 0.0) {
        const double widened = (double)produced;
        return memcmp(&widened, &expected, sizeof expected) == 0;
    }
    return difference <= TOLERANCE;
}

int main(int argc, char **argv)
{
    const char *path = (argc > 1) ? argv[1] : "test_vectors.csv";
    char line[LINE_LENGTH];
    ${prefix}_state state;
    long rows = 0;
    double deviation = 0.0;
    FILE *file = fopen(path, "r");
    if (file == NULL) {
        fprintf(stderr, "harness: cannot open %s\\n", path);
        return 2;
    }
    ${prefix}_init(&state);
    if (fgets(line, sizeof line, file) == NULL || strncmp(line, "k,t,reference,measurement,u", 27) != 0) {
        fprintf(stderr, "harness: %s: expected the header k,t,reference,measurement,u\\n", path);
        fclose(file);
        return 2;
    }
    while (fgets(line, sizeof line, file) != NULL) {
        long sample;
        double values[4];
        ${real} u;
        if (!parse(line, &sample, values)) {
            fprintf(stderr, "harness: %s: unreadable row after sample %ld: %s", path, rows - 1, line);
            fclose(file);
            return 2;
        }
        u = ${prefix}_step(&state, (${real})values[1], (${real})values[2]);
        if (!matches(u, values[3], &deviation)) {
            fprintf(stderr, "harness: MISMATCH at sample k = %ld (t = %.17g s): u = %.17g (%a), expected %.17g (%a), "
                    "difference %.3g%s\\n", sample, values[0], (double)u, (double)u, values[3], values[3],
                    fabs((double)u - values[3]), state.fault ? "; the controller latched a fault" : "");
            fclose(file);
            return 1;
        }
        ++rows;
    }
    fclose(file);
    if (rows == 0) {
        fprintf(stderr, "harness: %s: no test vectors\\n", path);
        return 2;
    }
    printf("harness: %ld samples of %s match (%s; largest |du| = %.3g rudder units)\\n", rows, path,
           TOLERANCE == 0.0 ? "bit for bit" : "within the tolerance", deviation);
    return 0;
}
""")

MAKEFILE = Template("""\
# Build and check the exported controller ${prefix} (C99). make check: the harness replays test_vectors.csv.
CC ?= cc
CFLAGS ?= -std=c99 -Wall -Wextra -Wpedantic -Werror -O2
# Always added, even with your own CFLAGS: a fused multiply-add would break the bit-identity with the kernel.
FPFLAGS := -ffp-contract=off
SANITIZE := -fsanitize=address,undefined -fno-sanitize-recover=all -fno-omit-frame-pointer -g

.PHONY: all check sanitize valgrind clean

all: harness lib${prefix}.so ${prefix}.o

harness: main.c ${prefix}.c ${prefix}.h
\t$$(CC) $$(CFLAGS) $$(FPFLAGS) -o $$@ main.c ${prefix}.c

check: harness
\t./harness test_vectors.csv

lib${prefix}.so: ${prefix}.c ${prefix}.h
\t$$(CC) $$(CFLAGS) $$(FPFLAGS) -fPIC -shared -o $$@ ${prefix}.c

${prefix}.o: ${prefix}.c ${prefix}.h
\t$$(CC) $$(CFLAGS) $$(FPFLAGS) -c -o $$@ ${prefix}.c

harness-sanitize: main.c ${prefix}.c ${prefix}.h
\t$$(CC) $$(CFLAGS) $$(FPFLAGS) $$(SANITIZE) -o $$@ main.c ${prefix}.c

sanitize: harness-sanitize
\t./harness-sanitize test_vectors.csv

valgrind: harness
\tvalgrind --error-exitcode=3 --leak-check=full --errors-for-leak-kinds=all -q ./harness test_vectors.csv

clean:
\trm -f harness harness-sanitize lib${prefix}.so ${prefix}.o
""")


def main_source(prefix: str, precision: str, tolerance: float) -> str:
    """The text of main.c: bit for bit in double (tolerance 0), within tolerance (rudder units) in single."""
    rule = ("Double build: each u must equal the reference kernel's bit for bit." if tolerance == 0.0 else
            f"Single build: each u within {tolerance!r} rudder units of the double reference kernel's.")
    return MAIN.substitute(prefix=prefix, real=C_TYPES[precision], rule=rule,
                           tolerance=hexadecimal(tolerance, "double"))


def makefile(prefix: str) -> str:
    """The text of the Makefile."""
    return MAKEFILE.substitute(prefix=prefix)


def write_vectors(trace: pd.DataFrame, path: Path) -> pd.DataFrame:
    """test_vectors.csv from a kernel trace: k, t, reference r, measurement z, u, each value's shortest exact repr."""
    frame = pd.DataFrame({"k": np.arange(len(trace)), "t": trace.t.to_numpy(), "reference": trace.r.to_numpy(),
                          "measurement": trace.z.to_numpy(), "u": trace.u.to_numpy()})
    lines = [",".join(VECTOR_COLUMNS)]
    lines += [f"{k},{t!r},{r!r},{z!r},{u!r}" for k, t, r, z, u in
              zip(frame.k.tolist(), frame.t.tolist(), frame.reference.tolist(), frame.measurement.tolist(),
                  frame.u.tolist())]
    Path(path).write_text("\n".join(lines) + "\n")
    return frame


def read_vectors(path: Path) -> pd.DataFrame:
    """test_vectors.csv back, exactly (Python's float() reads the shortest repr back to the same double)."""
    rows = [line.split(",") for line in Path(path).read_text().splitlines()[1:]]
    return pd.DataFrame({name: [float(row[i]) if i else int(row[i]) for row in rows]
                         for i, name in enumerate(VECTOR_COLUMNS)})
