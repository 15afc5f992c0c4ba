"""python -m analysis.readme_tables [--check] [--record-...]: the README's result tables from recorded inputs.

Each generated part of README.md sits between `<!-- generated: NAME -->` and `<!-- end generated: NAME -->`. The
inputs are small CSV files in tests/data/readme/, recorded from run folders with the --record-* options; without
options the command rewrites the marked parts from them, and --check only says whether README.md is up to date.
"""

import argparse
import re
import sys
from pathlib import Path

import pandas as pd

from analysis import readme_optimum, readme_sections
from analysis.common import report_errors, run_config, write_csv, write_text
from fpid import store
from fpid.names import PARAMETER_NAMES

ROOT = Path(__file__).resolve().parents[1]
README = ROOT / "README.md"
DATA = ROOT / "tests" / "data" / "readme"
SECTIONS = {**readme_sections.SECTIONS, **readme_optimum.SECTIONS}  # name -> the function writing that part
MARK = re.compile(r"(<!-- generated: (?P<name>[\w-]+) -->\n)(?P<body>.*?)(<!-- end generated: (?P=name) -->)", re.S)


def render(text: str, data: Path = DATA) -> str:
    """README text with every generated part rewritten from the recorded inputs in data."""
    names = [match.group("name") for match in MARK.finditer(text)]
    unknown = [name for name in names if name not in SECTIONS]
    if unknown:
        raise ValueError(f"README.md: no generator for the marked part {unknown[0]!r} (known: {', '.join(SECTIONS)})")
    return MARK.sub(lambda match: match.group(1) + SECTIONS[match.group("name")](data).rstrip("\n") + "\n"
                    + match.group(4), text)


def record_paper(run: Path, data: Path) -> list[Path]:
    """paper_run.csv (metrics and parameters of each controller) and fuzzy_layer.csv (effort split, plain PID)."""
    from analysis.fuzzy_layer import effort_split, tuned_plain_pid
    from fpid.problem.problem import Problem

    metrics = store.read_table(run / "metrics.parquet")
    params = store.read_table(run / "params.parquet")
    rows = metrics.merge(params, on="controller")
    cfg = run_config(run)
    problem = Problem(cfg)
    thetas = params.set_index("controller")[list(PARAMETER_NAMES)]
    tuned = effort_split(problem, thetas.loc["pso_fuzzy_pid"].to_numpy(float))
    base = effort_split(problem, thetas.loc["fuzzy_pid"].to_numpy(float))
    _, plain = tuned_plain_pid(cfg)
    layer = pd.DataFrame({"term": tuned.term, "tuned_share": tuned.share, "baseline_share": base.share})
    plain_row = pd.DataFrame([{"term": "plain PID", "J": plain.J, "ITAE": plain.ITAE, "Ts": plain.Ts}])
    paths = [data / "paper_run.csv", data / "fuzzy_layer.csv"]
    write_csv(rows, paths[0])
    write_csv(pd.concat([layer, plain_row], ignore_index=True), paths[1])
    return paths


def record_optimizers(study: Path, data: Path) -> list[Path]:
    """optimizers.csv: each run of an optimizer study (SWEEP/optimizers/optimizers.parquet) and its J*."""
    table = store.read_table(study)
    columns = ["optimizer", "seed", "budget", "best J", "feasible", "kp0", "ku", "evaluations to within 1 % of J*",
               "evaluations to within 0.1 % of J*", "ask+tell share (median batch)", "wall s", "J*",
               "J* judged against"]
    path = data / "optimizers.csv"
    write_csv(table[columns], path)
    references = study.parent / "references.parquet"
    if references.is_file():
        write_csv(store.read_table(references)[["optimizer", "seed", "budget", "best J", "feasible", *PARAMETER_NAMES]],
                  data / "optimizer_references.csv")
        return [path, data / "optimizer_references.csv"]
    return [path]


def record_open_choices(folder: Path, data: Path) -> list[Path]:
    """open_choices.csv: every alternative of analysis.open_choices (FOLDER/open_choices.parquet)."""
    path = data / "open_choices.csv"
    write_csv(store.read_table(folder / "open_choices.parquet"), path)
    return [path]


def readme_tables(check: bool, readme: Path = README, data: Path = DATA) -> bool:
    """Rewrite README's generated parts (or only compare with check); True when it was (or is) up to date."""
    text = readme.read_text()
    wanted = render(text, data)
    if wanted == text:
        return True
    if not check:
        write_text(wanted, readme)
    return False


def main(argv=None) -> None:
    """Command line entry point."""
    parser = argparse.ArgumentParser(prog="python -m analysis.readme_tables", description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--check", action="store_true", help="only say whether README.md matches its inputs (exit 1 "
                                                             "if not)")
    parser.add_argument("--record-paper", type=Path, metavar="RUN", help="record a seed-0 +experiment=paper run")
    parser.add_argument("--record-optimizers", type=Path, metavar="PARQUET",
                        help="record an optimizer study: SWEEP/optimizers/optimizers.parquet of analysis.optimizers")
    parser.add_argument("--record-open-choices", type=Path, metavar="DIR",
                        help="record analysis.open_choices' folder (holding open_choices.parquet)")
    parser.add_argument("--record-budgets", type=Path, metavar="DIR",
                        help="record the study across budgets: SWEEP/optimizers of analysis.optimizers")
    parser.add_argument("--record-soft", type=Path, metavar="DIR",
                        help="record the saturation_measure=soft study: SWEEP/optimizers, with references")
    parser.add_argument("--record-seeds", type=Path, nargs="+", metavar="SWEEP",
                        help="record the paper experiment's seed sweeps (one per optimizer)")
    parser.add_argument("--record-box", type=Path, metavar="DIR", help="record analysis.box's folder (box.parquet)")
    args = parser.parse_args(argv)
    recorded = []
    for option, recorder in ((args.record_paper, record_paper), (args.record_optimizers, record_optimizers),
                             (args.record_open_choices, record_open_choices),
                             (args.record_budgets, readme_optimum.record_budgets),
                             (args.record_soft, readme_optimum.record_soft),
                             (args.record_seeds, readme_optimum.record_seeds),
                             (args.record_box, readme_optimum.record_box)):
        if option is not None:
            recorded += report_errors("analysis.readme_tables",
                                      lambda recorder=recorder, option=option: recorder(option, DATA))
    if recorded:
        print(f"recorded: {', '.join(str(path.relative_to(ROOT)) for path in recorded)}")
    fresh = report_errors("analysis.readme_tables", lambda: readme_tables(args.check))
    if args.check:
        print("README.md matches its recorded inputs" if fresh else
              "README.md differs from its recorded inputs: run python -m analysis.readme_tables", file=sys.stderr)
        sys.exit(0 if fresh else 1)
    print("README.md was up to date" if fresh else f"README.md rewritten from {DATA.relative_to(ROOT)}/")


if __name__ == "__main__":
    main()
