"""The Hydra app: `python -m fpid.run +experiment=paper` tunes, compares and writes one run."""

import atexit
import logging
import os
import shutil
import signal
import sys
import traceback
from pathlib import Path

import hydra
import numpy as np
import pandas as pd
from hydra.core.hydra_config import HydraConfig
from hydra.types import RunMode
from omegaconf import DictConfig

from fpid import pareto, robust, store, sweep_resume
from fpid.config import Settings, renamed_key
from fpid.drawing import FigureWorker
from fpid.evaluate import Evaluator, WorkerError
from fpid.kernel import METRICS
from fpid.optimizers.options import MULTI_OBJECTIVE
from fpid.problem import Problem
from fpid.provenance import RunLock, RunRecord
from fpid.report import comparison_table, paper_condition
from fpid.tuning import tune
from fpid.used_folder import check_folder


class Interrupted(Exception):
    """SIGINT or SIGTERM arrived during a run."""


def controllers(problem: Problem, tuned: np.ndarray) -> dict[str, np.ndarray]:
    """The three compared parameter vectors: PID (ku = 0), baseline fuzzy PID, PSO-tuned fuzzy PID."""
    pid = problem.baseline.copy()
    pid[5] = 0.0
    return {"pid": pid, "fuzzy_pid": problem.baseline.copy(), "pso_fuzzy_pid": np.asarray(tuned, dtype=float)}


def progress_bar(total: int, name: str, enabled: bool):
    """A tqdm bar over the optimizer's closed-loop evaluations (or None)."""
    if not enabled:
        return None
    from tqdm import tqdm

    return tqdm(total=total, desc=name, unit="eval", file=sys.stderr, dynamic_ncols=True)


FRONT_STEPS = 5  # front points whose step responses are drawn


def eq7_optimum(cfg: DictConfig, evaluator: Evaluator) -> pd.Series:
    """The paper experiment's answer on the same problem: our PSO on eq. 7 (same seed), its metrics."""
    from omegaconf import OmegaConf

    from fpid.hydra_compose import CONFIG_DIR

    single = OmegaConf.create(OmegaConf.to_container(cfg, resolve=True))
    single.optimizer = OmegaConf.load(CONFIG_DIR / "optimizer" / "pso.yaml")
    problem = Problem(single)
    theta = tune(single, problem=problem, evaluator=evaluator).best_theta
    return pd.concat([pd.Series(theta, index=list(problem.names)), problem.evaluate(theta).iloc[0]])


def write_front(problem: Problem, result, directory: Path, draw: bool, eq7: pd.Series) -> None:
    """A multi-objective run: hypervolume per batch into the history, pareto.parquet, the front's figures."""
    objectives = problem.settings.optimizer.options.objectives
    result.history["hypervolume"] = pareto.hypervolume_by_batch(result.history, problem, objectives)
    front = pareto.front(result.history, problem, objectives)
    store.write_table(front, directory / "pareto.parquet")
    say(directory, f"Pareto front: {len(front)} feasible non-dominated points, hypervolume "
        f"{result.history.hypervolume.iloc[-1]:.4f} (objectives / baseline, reference {pareto.REFERENCE})")
    better = front[(front.ITAE < 0.99 * eq7.ITAE) & (front.Eu < 0.99 * eq7.Eu)]
    best = (f" (best ITAE {better.ITAE.min():.4g} at Eu {better.loc[better.ITAE.idxmin(), 'Eu']:.5g})"
            if len(better) else "")
    say(directory, f"eq. 7 optimum (PSO, same seed): ITAE {eq7.ITAE:.4g}, Eu {eq7.Eu:.5g}; front points better in "
        f"both by over 1 %: {len(better)}{best}")
    if not draw or front.empty:
        return
    from fpid import figures

    evaluated = result.history[pareto.feasible(result.history, problem)]
    baseline = problem.baseline_metrics
    figures.save(figures.pareto_figure(front, evaluated, baseline, eq7, objectives),
                 directory / "figures" / "pareto.png")
    picks = np.unique(np.linspace(0, len(front) - 1, FRONT_STEPS).round().astype(int))
    traces = {f"{objectives[0]} {front[objectives[0]].iloc[i]:.3g}, {objectives[1]} {front[objectives[1]].iloc[i]:.4g}":
              problem.simulate(front.loc[i, list(problem.names)].to_numpy(dtype=float)) for i in picks}
    figures.save(figures.front_steps_figure(traces), directory / "figures" / "pareto_steps.png")


def say(directory: Path, text: str, stream=None) -> None:
    """Print text (to stdout, or stream) and append it to the run's run.log, which keeps the console's record."""
    print(text, file=stream or sys.stdout)
    log = Path(directory) / "run.log"
    try:
        with open(log, "a") as handle:
            handle.write(text + "\n")
    except OSError:  # a full disk or a removed folder: the console still has the line
        return


def warn_about(problem: Problem, directory: Path) -> None:
    """Lines on stderr for settings that run but mislead: more workers than cores, a baseline that never settles."""
    workers, cores = problem.settings.workers, os.cpu_count() or 1
    if workers > cores:
        say(directory, f"fpid: warning: workers={workers} on a machine with {cores} cores: the extra workers only "
            "share them (and each holds a copy of the problem)", sys.stderr)
    base = problem.condition_baselines[0]  # the baseline's raw metrics in the run's own condition
    if not base[METRICS.index("stable")]:
        say(directory, f"fpid: warning: the baseline fuzzy PID is not stable within sim.duration = "
            f"{problem.settings.sim.duration:g} s (Ts {base[METRICS.index('Ts')]:.3g} s): every J is normalised "
            "by an unsettled response; lengthen sim.duration", sys.stderr)


def run(cfg: DictConfig, directory: Path) -> pd.DataFrame:
    """Tune and compare the three controllers, write every run file into directory; metrics back."""
    directory = Path(directory)
    problem = Problem(cfg)
    resume = bool(cfg.get("resume", False))
    warn_about(problem, directory)
    drawing = FigureWorker(directory) if cfg.get("figures", True) else None  # forks before the pool does
    try:
        return _tune_and_write(cfg, directory, problem, resume, drawing)
    except BaseException:
        if drawing is not None:
            drawing.cancel()
        raise


def _tune_and_write(cfg: DictConfig, directory: Path, problem: Problem, resume: bool, drawing) -> pd.DataFrame:
    """The body of run(): tune, compare, write every run file; the figures through `drawing`."""
    optimizer = problem.settings.optimizer
    size = store.checkpoint_size(directory) if resume else None
    if size is not None:
        say(directory, f"fpid: resuming {directory} after batch {size[0]} ({size[1]} of {optimizer.budget} "
            "evaluations done)", sys.stderr)
    bar = progress_bar(optimizer.budget, optimizer.name, bool(cfg.get("progress", True)))

    def report(evaluations, best):
        if bar is not None:
            bar.n = evaluations
            bar.set_postfix(best_J=f"{best.J:.4f}", feasible=bool(best.feasible))

    with Evaluator(problem, problem.settings.workers) as evaluator:
        try:
            result = tune(cfg, problem=problem, evaluator=evaluator, checkpoint=directory, resume=resume,
                          on_batch=report)
        finally:
            if bar is not None:
                bar.close()
    if optimizer.name in MULTI_OBJECTIVE:
        with Evaluator(problem, problem.settings.workers) as evaluator:
            optimum = eq7_optimum(cfg, evaluator)
        write_front(problem, result, directory, bool(cfg.get("figures", True)), optimum)
    parameters = controllers(problem, result.best_theta)
    if problem.scenario_index:
        parameters[robust.NOMINAL], nominal = robust.tune_nominal(cfg)
    names = list(parameters)
    X = np.vstack([parameters[name] for name in names])
    raw = problem.raw_metrics(X)  # every condition of every controller, simulated once
    metrics = problem.score(raw)
    metrics.insert(0, "controller", names)
    robust_text = None
    if problem.scenario_index:
        scenarios = robust.scenario_table(problem, names, raw)
        store.write_table(scenarios, directory / "scenarios.parquet")
        metrics["nominal_J"] = nominal.score(raw[:, :1]).J.to_numpy()  # condition 0 is the nominal problem's own
        robust_text = robust.summary(scenarios, dict(zip(names, metrics.nominal_J)))
    params = pd.DataFrame(X, columns=list(problem.names))
    params.insert(0, "controller", names)
    store.write_table(result.history, directory / "history.parquet")
    store.write_table(result.timing, directory / "timing.parquet")
    if cfg.get("traces", True) or drawing is not None:
        traces = {name: problem.simulate(parameters[name]) for name in names}
        if drawing is not None:  # the child draws while this process writes the other files
            drawing.draw(traces, result.history, problem.settings.controller.u_max)
        if cfg.get("traces", True):
            store.write_traces(traces, directory / "traces.mcap")
    store.write_table(params, directory / "params.parquet")
    store.write_table(metrics, directory / "metrics.parquet")
    if drawing is not None:
        drawing.finish()
    say(directory, comparison_table(metrics, params, paper_condition(problem.settings)))
    if robust_text is not None:
        say(directory, "robust tuning (J: the aggregate over fitness.scenarios; nominal J: the run's own condition "
            "only)\n" + robust_text)
    say(directory, f"run written to {directory}")
    return metrics


def _raise_interrupt(signum, frame):
    raise Interrupted(signal.Signals(signum).name)


FRESH = (".hydra", "run.log", "run.json")  # what a run folder holds before any result


def _discard_if_fresh(directory: Path, resume: bool) -> None:
    """Remove a run dir this invocation just created when it failed before writing results."""
    if resume or not directory.is_dir():
        return
    if all(entry.name in FRESH for entry in directory.iterdir()):
        shutil.rmtree(directory, ignore_errors=True)


def _end(record, status: str, directory: Path, keep: bool) -> None:
    """Record how the run ended, then drop a folder that holds nothing worth keeping."""
    if record is not None and directory.is_dir():
        record.finish(status)
    _discard_if_fresh(directory, keep)


def end_without_teardown() -> None:
    """Exit 0 once Hydra returned: exit handlers run; module teardown (0.3 s) and idle joblib workers' (0.5 s) skipped."""
    loky = sys.modules.get("joblib.externals.loky.reusable_executor")
    executor = getattr(loky, "_executor", None)
    if executor is not None:  # the joblib launcher's workers have finished their jobs: stop them now
        executor.shutdown(wait=True, kill_workers=True)
    atexit._run_exitfuncs()  # joblib's and multiprocessing's clean-ups, flushed logs
    logging.shutdown()
    sys.stdout.flush()
    sys.stderr.flush()
    os._exit(0)


def interrupt_message(directory: Path, name: str, sweep_dir: Path | None = None) -> str:
    """What an interrupt leaves: how to resume from the checkpoint, or that there is nothing to resume."""
    checkpoint = directory / store.CHECKPOINT
    if sweep_dir is not None:
        return (f"sweep interrupted ({name}) in job {directory.name}; repeat the same multirun command with "
                f"hydra.sweep.dir={sweep_dir} resume=true: complete jobs are skipped, this one resumes"
                + (" from its checkpoint" if checkpoint.is_file() else ""))
    if checkpoint.is_file():
        return (f"interrupted ({name}); the last completed batch is in {checkpoint}.\nfpid: continue with the "
                f"same overrides plus hydra.run.dir={directory} resume=true")
    return f"interrupted ({name}) before the first batch completed: nothing to resume; start the run again"


@hydra.main(version_base="1.3", config_path="../conf", config_name="config")
def main(cfg: DictConfig) -> None:
    """Entry point: validate, run, and turn bad input or an interrupt into one clear line."""
    hydra_config = HydraConfig.get()
    directory = Path(hydra_config.runtime.output_dir)
    debug = bool(cfg.get("debug", False))
    resume = bool(cfg.get("resume", False))
    overrides = list(hydra_config.overrides.task)
    sweep_dir = Path(hydra_config.sweep.dir) if hydra_config.mode == RunMode.MULTIRUN else None
    previous = {sig: signal.signal(sig, _raise_interrupt) for sig in (signal.SIGINT, signal.SIGTERM)}
    record = None
    try:
        Settings.parse(cfg)
        if resume and sweep_dir is not None:
            if sweep_resume.skip_if_complete(directory, sweep_dir, overrides):
                print(f"fpid: {directory}: complete, skipped (resume)")
                return
            if not (directory / store.CHECKPOINT).is_file():  # a job the interrupted sweep never reached
                cfg.resume = resume = False
        with RunLock(directory):
            record = RunRecord(directory, overrides)
            run(cfg, directory)
            record.finish("complete")
    except (ValueError, store.RunFileError) as error:
        if debug:
            traceback.print_exc()
        say(directory, f"fpid: error: {error}", sys.stderr)
        _end(record, "failed", directory, resume)
        sys.exit(2)
    except WorkerError as error:
        say(directory, f"fpid: error: {error}; resume with hydra.run.dir={directory} resume=true", sys.stderr)
        _end(record, "failed", directory, resume=True)
        sys.exit(1)
    except (Interrupted, KeyboardInterrupt) as error:
        say(directory, f"\nfpid: {interrupt_message(directory, str(error) or 'SIGINT', sweep_dir)}", sys.stderr)
        _end(record, "interrupted", directory, resume or (directory / store.CHECKPOINT).is_file())
        sys.exit(130)
    finally:
        for sig, handler in previous.items():
            signal.signal(sig, handler)


if __name__ == "__main__":
    moved = renamed_key(sys.argv[1:]) or check_folder(sys.argv[1:])
    if moved:
        print(f"fpid: error: {moved}", file=sys.stderr)
        sys.exit(2)
    try:
        main()
        end_without_teardown()
    except KeyboardInterrupt:  # between a sweep's jobs, outside any run's own handler
        print("\nfpid: interrupted between jobs; repeat the same command with resume=true (and the same "
              "hydra.sweep.dir) to go on", file=sys.stderr)
        sys.exit(130)
