"""python -m analysis.landscape RUN [OUT_DIR]: how eq. 7 looks around a run's tuned controller (cliffs, the wedge).

Slices through the tuned θ along each parameter (across its whole range, and locally at a millionth of the range
per point) count J's jumps and measure the feasible interval around θ; Gaussian samples around θ in unit
coordinates (each range scaled to 1) give the share within 0.1 % of its J at each spread.
"""

import argparse
import sys
from pathlib import Path

import numpy as np
import pandas as pd

from analysis.common import markdown_table, progress, run_config, simulating, write_text
from fpid import store
from fpid.names import PARAMETER_NAMES
from fpid.problem.problem import Problem

JUMP = 0.05  # a J step larger than this between neighbouring slice points is a cliff (one saturated sample: 0.1)
CLOSE = 1e-3  # samples within this share of θ's J
SPREADS = (1e-3, 1e-2, 3e-2)  # Gaussian σ in unit coordinates
WRITTEN = ("slices.parquet", "samples.parquet", "report.md")


def feasible_interval(problem: Problem, theta: np.ndarray, index: int, points: int) -> dict:
    """How far one parameter stays feasible below and above θ, in shares of its range (1e-6 per point; the box ends it).

    A side's value is the window's half-width (points // 2 × 1e-6) when the whole window is feasible.
    """
    low, high = problem.bounds[index]
    offsets = np.arange(-(points // 2), points // 2 + 1)
    values = theta[index] + offsets * 1e-6 * (high - low)
    inside = (values >= low) & (values <= high)
    X = np.repeat(theta[None], inside.sum(), 0)
    X[:, index] = values[inside]
    feasible = np.zeros(len(values), dtype=bool)
    feasible[inside] = problem.evaluate(X).feasible.to_numpy()
    centre = points // 2
    below, above = feasible[:centre][::-1], feasible[centre + 1:]
    reach = [int(np.argmin(side)) if not side.all() else len(side) for side in (below, above)]
    return {"feasible below (share of range)": reach[0] * 1e-6 if feasible[centre] else 0.0,
            "feasible above (share of range)": reach[1] * 1e-6 if feasible[centre] else 0.0}


def slices(problem: Problem, theta: np.ndarray, points: int, local_points: int) -> pd.DataFrame:
    """Per parameter: J's jumps > JUMP on a slice of `points` across its range, and the local feasible interval."""
    rows = []
    for index, name in enumerate(progress(PARAMETER_NAMES, "landscape: slices", "parameter")):
        X = np.repeat(theta[None], points, 0)
        X[:, index] = np.linspace(*problem.bounds[index], points)
        J = problem.evaluate(X).J.to_numpy()
        jumps = np.abs(np.diff(J))
        rows.append({"parameter": name, "value": theta[index], f"jumps > {JUMP:g}": int((jumps > JUMP).sum()),
                     "largest jump": float(jumps.max()),
                     **feasible_interval(problem, theta, index, local_points)})
    return pd.DataFrame(rows)


def samples(problem: Problem, theta: np.ndarray, J: float, count: int, seed: int) -> pd.DataFrame:
    """Per spread: the share of Gaussian samples around θ (unit coordinates, clipped to the box) within CLOSE of J."""
    rng = np.random.default_rng(seed)
    low, high = problem.bounds[:, 0], problem.bounds[:, 1]
    unit = (theta - low) / (high - low)
    rows = []
    for spread in progress(SPREADS, "landscape: Gaussian samples", "spread"):
        U = np.clip(unit + spread * rng.standard_normal((count, len(theta))), 0.0, 1.0)
        scores = problem.evaluate(low + U * (high - low))
        rows.append({"sigma (unit coordinates)": spread, "samples": count,
                     f"within {CLOSE * 100:g} % of J": float((scores.J.to_numpy() <= J * (1 + CLOSE)).mean()),
                     "feasible": float(scores.feasible.mean())})
    return pd.DataFrame(rows)


def landscape(run: Path, out_dir: Path, points: int = 2001, local_points: int = 2001, count: int = 4000,
              seed: int = 0) -> tuple[pd.DataFrame, pd.DataFrame]:
    """Write OUT_DIR/{slices.parquet, samples.parquet, report.md} for the run's tuned θ; both tables back."""
    problem = Problem(run_config(run))
    params = store.read_table(run / "params.parquet").set_index("controller").loc["pso_fuzzy_pid"]
    theta = params[list(PARAMETER_NAMES)].to_numpy(float)
    J = float(problem.evaluate(theta).J.iloc[0])
    cuts, spread = slices(problem, theta, points, local_points), samples(problem, theta, J, count, seed)
    store.write_table(cuts, out_dir / WRITTEN[0])
    store.write_table(spread, out_dir / WRITTEN[1])
    write_text("\n".join([
        f"# eq. 7 around the tuned controller of {run}", "",
        f"J = {J:.7f} at " + ", ".join(f"{name} = {value:.6g}" for name, value in zip(PARAMETER_NAMES, theta))
        + ".", "",
        f"Slices along each parameter: {points} points across its range (jumps of J above {JUMP:g} between "
        f"neighbours), and {local_points} points at 1e-6 of the range each around θ (how far it stays feasible inside "
        f"the box; {local_points // 2 * 1e-6:g} is the whole window).", "",
        markdown_table(cuts), "", f"Gaussian samples around θ in unit coordinates (seed {seed}):", "",
        markdown_table(spread), ""]), out_dir / WRITTEN[2])
    return cuts, spread


def main(argv=None) -> None:
    """Command line entry point."""
    parser = argparse.ArgumentParser(prog="python -m analysis.landscape", description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("run", type=Path, help="a run folder (its tuned controller and settings)")
    parser.add_argument("out_dir", type=Path, nargs="?",
                        help="where the tables and report.md go (default RUN/landscape)")
    parser.add_argument("--points", type=int, default=2001, help="points per slice across a range (default 2001)")
    parser.add_argument("--samples", type=int, default=4000, help="Gaussian samples per spread (default 4000)")
    parser.add_argument("--seed", type=int, default=0, help="seed of the samples (default 0)")
    args = parser.parse_args(argv)
    out_dir = args.out_dir or args.run / "landscape"
    cuts, spread = simulating("analysis.landscape", lambda: landscape(args.run, out_dir, args.points, args.points,
                                                                      args.samples, args.seed))
    print(markdown_table(cuts), file=sys.stderr)
    print(markdown_table(spread), file=sys.stderr)
    print(f"written to {out_dir}: {', '.join(WRITTEN)}")


if __name__ == "__main__":
    main()
