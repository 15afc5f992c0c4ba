"""`python -m fpid.export RUN_DIR`: write a run's tuned controller as C99 with its harness, vectors and README."""

import argparse
import os
import sys
import time

USAGE = """python -m fpid.export RUN_DIR [--controller pso_fuzzy_pid] [--out DIR] [--precision double|single]
                         [--prefix NAME] [--no-trace-check]"""
EPILOG = """Then: make -C DIR check   (the harness replays test_vectors.csv; double: bit for bit).
Example: python -m fpid.export runs/paper/2026-01-01_00-00-00 --out build/depth && make -C build/depth check"""


def arguments(argv):
    """The parsed command line."""
    parser = argparse.ArgumentParser(prog="python -m fpid.export", usage=USAGE, epilog=EPILOG,
                                     description=__doc__.split(": ", 1)[1],
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("run_dir", metavar="RUN_DIR", help="a finished run folder of python -m fpid.run")
    parser.add_argument("--controller", default="pso_fuzzy_pid",
                        help="row of params.parquet: pso_fuzzy_pid (default), fuzzy_pid, pid, ...")
    parser.add_argument("--out", default=None, help="output folder (default RUN_DIR/export/PREFIX-PRECISION)")
    parser.add_argument("--precision", default="double", choices=("double", "single"),
                        help="double: bit for bit the kernel (default); single: float, for an FPU without double")
    parser.add_argument("--prefix", default=None, help="C name prefix and file name (default: the controller's name)")
    parser.add_argument("--no-trace-check", action="store_true",
                        help="skip comparing the kernel's u with the run's traces.mcap")
    return parser.parse_args(argv)


def main(argv=None) -> int:
    """Run the export; one line on success, one error line (exit 2) on bad input."""
    args = arguments(sys.argv[1:] if argv is None else argv)
    started = time.perf_counter()
    from fpid.export import export_run
    from fpid.model.compiling import compile_notice
    from fpid.store.files import RunFileError

    try:
        with compile_notice(lambda text: print(f"fpid.export: {text}", file=sys.stderr)):
            result = export_run(args.run_dir, args.controller, args.out, args.precision, args.prefix,
                                not args.no_trace_check)
    except (ValueError, RunFileError) as error:
        print(f"fpid.export: error: {error}", file=sys.stderr)
        return 2
    print(f"fpid.export: {result.prefix}.h, {result.prefix}.c, main.c, Makefile, test_vectors.csv "
          f"({len(result.u)} samples), README.md in {result.directory} ({time.perf_counter() - started:.2f} s); "
          f"check with: make -C {result.directory} check")
    return 0


def exit_without_teardown(status: int) -> None:
    """Flush and leave: numba's, pandas' and pyarrow's module teardown (a few tenths of a second) skipped."""
    for stream in (sys.stdout, sys.stderr):
        try:
            stream.flush()
        except (OSError, ValueError):  # a closed pipe: nothing more to show
            pass
    os._exit(status)


if __name__ == "__main__":
    exit_without_teardown(main())
