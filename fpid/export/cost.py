"""`python -m fpid.export.cost EXPORT_DIR...`: ns per step, object sizes (bytes), instructions, M4 estimate."""

import argparse
import json
import re
import shutil
import subprocess
import sys
from collections.abc import Callable
from pathlib import Path

from fpid.export import cortex_m4
from fpid.export.verify import STRICT_FLAGS, compiler

BENCH = r"""
#define _POSIX_C_SOURCE 199309L
#include <stdio.h>
#include <stdlib.h>
#include <time.h>
#include "@PREFIX@.h"
#if defined(__x86_64__)
#include <x86intrin.h>
#endif

static double now_ns(void)
{
    struct timespec t;
    clock_gettime(CLOCK_MONOTONIC, &t);
    return (double)t.tv_sec * 1e9 + (double)t.tv_nsec;
}

static int ascending(const void *a, const void *b)
{
    const double x = *(const double *)a, y = *(const double *)b;
    return (x > y) - (x < y);
}

int main(int argc, char **argv)
{
    static char line[512];
    FILE *file = fopen(argc > 1 ? argv[1] : "test_vectors.csv", "r");
    const int repeats = argc > 2 ? atoi(argv[2]) : 201;
    double *reference = NULL, *measurement = NULL, *per_call = NULL, *ticks = NULL, sum = 0.0;
    long n = 0, capacity = 0, k;
    int r;
    @PREFIX@_state state;
    if (file == NULL || fgets(line, sizeof line, file) == NULL) return 2;
    while (fgets(line, sizeof line, file) != NULL) {
        double t, ref, meas, u;
        long index;
        if (sscanf(line, "%ld,%lf,%lf,%lf,%lf", &index, &t, &ref, &meas, &u) != 5) return 2;
        if (n == capacity) {
            capacity = capacity ? 2 * capacity : 1024;
            reference = realloc(reference, (size_t)capacity * sizeof *reference);
            measurement = realloc(measurement, (size_t)capacity * sizeof *measurement);
        }
        reference[n] = ref;
        measurement[n] = meas;
        ++n;
    }
    fclose(file);
    per_call = malloc((size_t)repeats * sizeof *per_call);
    ticks = malloc((size_t)n * sizeof *ticks);
    for (r = -5; r < repeats; ++r) { /* five warm-up replays */
        double start;
        @PREFIX@_init(&state);
        start = now_ns();
        for (k = 0; k < n; ++k) {
            sum += (double)@PREFIX@_step(&state, (@REAL@)reference[k], (@REAL@)measurement[k]);
        }
        if (r >= 0) per_call[r] = (now_ns() - start) / (double)n;
    }
    qsort(per_call, (size_t)repeats, sizeof *per_call, ascending);
#if defined(__x86_64__)
    {
        double overhead[1001];
        unsigned int aux;
        for (k = 0; k < 1001; ++k) {
            unsigned long long a = __rdtscp(&aux), b = __rdtscp(&aux);
            overhead[k] = (double)(b - a);
        }
        qsort(overhead, 1001, sizeof *overhead, ascending);
        @PREFIX@_init(&state);
        for (k = 0; k < n; ++k) {
            unsigned long long a = __rdtscp(&aux), b;
            sum += (double)@PREFIX@_step(&state, (@REAL@)reference[k], (@REAL@)measurement[k]);
            b = __rdtscp(&aux);
            ticks[k] = (double)(b - a) - overhead[500];
        }
        qsort(ticks, (size_t)n, sizeof *ticks, ascending);
        printf("{\"tsc_ticks_median\": %.1f, \"tsc_overhead\": %.1f, ", ticks[n / 2], overhead[500]);
    }
#else
    printf("{");
#endif
    printf("\"ns_median\": %.2f, \"ns_min\": %.2f, \"ns_max\": %.2f, \"steps\": %ld, \"repeats\": %d, \"sink\": %g}\n",
           per_call[repeats / 2], per_call[0], per_call[repeats - 1], n, repeats, sum);
    free(reference); free(measurement); free(per_call); free(ticks);
    return 0;
}
"""


def export_facts(directory: Path) -> tuple[str, str]:
    """(prefix, precision) of an export folder, read from its header."""
    header = next(directory.glob("*.h"))
    precision = "single" if re.search(r"float \w+_step\(", header.read_text()) else "double"
    return header.stem, precision


def run(command, **options) -> subprocess.CompletedProcess:
    """A command, captured; CalledProcessError with its output on failure."""
    result = subprocess.run([str(part) for part in command], capture_output=True, text=True, **options)
    if result.returncode != 0:
        raise RuntimeError(f"{' '.join(map(str, command))}: exit {result.returncode}\n{result.stderr[-3000:]}")
    return result


def host_timing(directory: Path, prefix: str, precision: str, repeats: int) -> dict:
    """ns (and TSC ticks) per step on this machine: median of `repeats` replays of the vectors, and per call."""
    work = directory / "cost"
    work.mkdir(exist_ok=True)
    source = work / "bench.c"
    source.write_text(BENCH.replace("@PREFIX@", prefix).replace("@REAL@", "double" if precision == "double"
                                                                else "float"))
    binary = work / "bench"
    run([compiler(), "-std=gnu99", "-O2", "-ffp-contract=off", f"-I{directory}", "-o", binary, source,
         directory / f"{prefix}.c"])
    return json.loads(run([binary, directory / "test_vectors.csv", repeats]).stdout)


def object_size(directory: Path, prefix: str) -> dict:
    """text, data and bss (bytes) of NAME.o built with the strict flags on this machine."""
    obj = directory / "cost" / f"{prefix}.o"
    run([compiler(), *STRICT_FLAGS, "-c", "-o", obj, directory / f"{prefix}.c"])
    return parse_size(run(["size", obj]).stdout)


def parse_size(text: str) -> dict:
    """The text/data/bss columns of `size` output."""
    values = text.splitlines()[1].split()
    return {"text": int(values[0]), "data": int(values[1]), "bss": int(values[2])}


def callgrind(directory: Path, prefix: str) -> dict | None:
    """Instructions per NAME_step call (x86-64, inclusive), from valgrind --tool=callgrind on the harness."""
    if shutil.which("valgrind") is None:
        return None
    work = directory / "cost"
    harness = work / "harness"
    run([compiler(), *STRICT_FLAGS, "-g", "-o", harness, directory / "main.c", directory / f"{prefix}.c"])
    out = work / "callgrind.out"
    run(["valgrind", "--tool=callgrind", f"--toggle-collect={prefix}_step", f"--callgrind-out-file={out}",
         harness, directory / "test_vectors.csv"])
    text = out.read_text()
    total = int(re.search(r"^(?:summary|totals): (\d+)", text, re.M).group(1))
    steps = sum(1 for _ in open(directory / "test_vectors.csv")) - 1
    return {"instructions_per_step": total / steps, "steps": steps}


def measure(directory: Path, repeats: int = 201, say: Callable[[str], None] = lambda text: None) -> dict:
    """Every cost figure of one export folder; say(text) announces each stage (the Cortex-M4 one with a bar)."""
    directory = Path(directory).resolve()
    prefix, precision = export_facts(directory)
    (directory / "cost").mkdir(exist_ok=True)
    say(f"{directory.name}: timing {repeats} replays of the vectors on this host, the object's size, callgrind")
    figures = {"folder": str(directory), "prefix": prefix, "precision": precision,
               "host": host_timing(directory, prefix, precision, repeats),
               "size_host_o": object_size(directory, prefix), "callgrind": callgrind(directory, prefix)}
    if not cortex_m4.available():
        say(f"{directory.name}: no Cortex-M4 figures ({cortex_m4.TOOLCHAIN} or qemu-arm not on PATH)")
    from tqdm import tqdm

    with tqdm(desc=f"{directory.name}: Cortex-M4 instructions traced under qemu", unit="", unit_scale=True,
              file=sys.stderr, dynamic_ncols=True, disable=not cortex_m4.available()) as bar:
        figures["cortex_m4"] = cortex_m4.estimate(directory, prefix, precision, bar.update)
    return figures


def main(argv=None) -> int:
    """Print the figures of each export folder as JSON lines."""
    parser = argparse.ArgumentParser(prog="python -m fpid.export.cost", description=__doc__.split(": ", 1)[1])
    parser.add_argument("folders", nargs="+", metavar="EXPORT_DIR", help="folders written by python -m fpid.export")
    parser.add_argument("--repeats", type=int, default=201, help="replays of the vectors timed (median taken)")
    args = parser.parse_args(sys.argv[1:] if argv is None else argv)
    for folder in args.folders:
        print(json.dumps(measure(Path(folder), args.repeats, lambda text: print(f"fpid.export.cost: {text}",
                                                                                 file=sys.stderr)), indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
