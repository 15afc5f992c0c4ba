"""One run's work: build the problem, tune, compare the controllers and write every run file."""

import os
import shutil
import sys
import time
from pathlib import Path

import numpy as np
import pandas as pd
from omegaconf import DictConfig

from fpid.model.compiling import compile_notice
from fpid.model.simd import BLOCKS
from fpid.names import CONTROLLERS, KU, NOMINAL, STABLE, TS
from fpid.problem import pareto, robust
from fpid.problem.problem import Problem
from fpid.settings.compose import group_option, nominal_config
from fpid.settings.memory import check_disk
from fpid.settings.options import MULTI_OBJECTIVE
from fpid.store.captions import captions, console_names, tuned_label
from fpid.store.checkpoint import checkpoint_size
from fpid.store.drawing import FigureWorker
from fpid.store.files import say
from fpid.store.report import comparison_table, paper_condition
from fpid.store.tables import write_table
from fpid.store.traces import write_traces
from fpid.tuning.loop import tune
from fpid.tuning.pool import WorkerPool


def controllers(problem: Problem, tuned: np.ndarray) -> dict[str, np.ndarray]:
    """The three compared parameter vectors: PID (ku = 0), baseline fuzzy PID, PSO-tuned fuzzy PID."""
    pid = problem.baseline.copy()
    pid[KU] = 0.0
    return {"pid": pid, "fuzzy_pid": problem.baseline.copy(), "pso_fuzzy_pid": np.asarray(tuned, dtype=float)}


def progress_bar(total: int, name: str, enabled: bool, done: int = 0):
    """A tqdm bar over the optimizer's closed-loop evaluations (or None); done: evaluations a resume starts from."""
    if not enabled:
        return None
    from tqdm import tqdm

    return tqdm(total=total, initial=done, desc=name, unit="eval", file=sys.stderr, dynamic_ncols=True)


def reporter(bar):
    """tune's on_batch: the bar's count, best J and feasibility after each batch (nothing without a bar).

    The bar's clock restarts at the first batch, so the optimizer's set-up (about a second to import pymoo and pycma)
    does not enter its rate and first ETA.
    """

    first = True

    def report(evaluations, best):
        nonlocal first
        if bar is None:
            return
        if first:  # the first batch of this process: the clock starts here, counting from it (tqdm clocks by time.time;
            now = time.time()  # its last print no earlier, or close() would think the bar never shown)
            bar.initial, bar.start_t, bar.last_print_t, first = evaluations, now, now, False
        bar.n = evaluations
        bar.set_postfix(best_J=f"{best.J:.4f}", feasible=bool(best.feasible))

    return report


def tune_with_bar(problem: Problem, workers: int, name: str, progress: bool, done: int = 0, **options):
    """tune(problem, **options) in a pool of workers with a bar named name (progress); done: evaluations resumed."""
    budget = problem.settings.optimizer.budget
    with WorkerPool(problem, workers) as pool:  # started before the bar, so its first rate is the tuning's own
        bar = progress_bar(budget, name, progress and budget > 0, done)
        try:
            return tune(problem, evaluator=pool, on_batch=reporter(bar), **options)
        finally:
            if bar is not None:
                bar.close()


def given_beside(settings) -> dict:
    """optimizer.budget = 0: the given controller beside what its source recorded (nothing beside it without one)."""
    if settings.optimizer.budget != 0:
        return {}
    given = settings.given
    if given is None or not given.recorded:
        return {"pso_fuzzy_pid": None}
    return {"pso_fuzzy_pid": (f"recorded in {given.source or 'its source'}:", given.recorded)}


FRONT_STEPS = 5  # front points whose step responses are drawn


def eq7_optimum(cfg: DictConfig, workers: int) -> pd.Series:
    """The paper experiment's answer on the same problem: our PSO on eq. 7 (same seed), its metrics."""
    from omegaconf import OmegaConf

    single = OmegaConf.create(OmegaConf.to_container(cfg, resolve=True))
    single.optimizer = group_option("optimizer", "pso")
    problem = Problem(single)
    theta = tune_with_bar(problem, workers, "pso on eq. 7", bool(cfg.get("progress", True))).best_theta
    return pd.concat([pd.Series(theta, index=list(problem.names)), problem.evaluate(theta).iloc[0]])


def tune_nominal(cfg: DictConfig, workers: int) -> tuple[np.ndarray, Problem]:
    """The best parameters of the same optimizer and seed on the nominal problem, and that problem."""
    problem = Problem(nominal_config(cfg))
    name = f"{problem.settings.optimizer.name}, nominal twin"
    return tune_with_bar(problem, workers, name, bool(cfg.get("progress", True))).best_theta, problem


def write_front(problem: Problem, result, directory: Path, draw: bool, eq7: pd.Series) -> None:
    """A multi-objective run: hypervolume per batch into the history, pareto.parquet, the front's figures."""
    objectives = problem.settings.optimizer.options.objectives
    result.history["hypervolume"] = pareto.hypervolume_by_batch(result.history, problem, objectives)
    front = pareto.front(result.history, problem, objectives)
    write_table(front, directory / "pareto.parquet")
    say(directory, f"Pareto front: {len(front)} feasible non-dominated points, hypervolume "
        f"{result.history.hypervolume.iloc[-1]:.4f} (objectives / baseline, reference {pareto.REFERENCE})")
    better = front[(front.ITAE < 0.99 * eq7.ITAE) & (front.Eu < 0.99 * eq7.Eu)]
    best = (f" (best ITAE {better.ITAE.min():.4g} at Eu {better.loc[better.ITAE.idxmin(), 'Eu']:.5g})"
            if len(better) else "")
    say(directory, f"eq. 7 optimum (PSO, same seed): ITAE {eq7.ITAE:.4g}, Eu {eq7.Eu:.5g}; front points better in "
        f"both by over 1 %: {len(better)}{best}")
    if not draw or front.empty:
        return
    from fpid.store import figures

    evaluated = result.history[pareto.feasible(result.history, problem)]
    baseline = problem.baseline_metrics
    figures.save(figures.pareto_figure(front, evaluated, baseline, eq7, objectives),
                 directory / "figures" / "pareto.png")
    picks = np.unique(np.linspace(0, len(front) - 1, FRONT_STEPS).round().astype(int))
    traces = {", ".join(figures.metric_text(name, front[name].iloc[i]) for name in objectives):
              problem.simulate(front.loc[i, list(problem.names)].to_numpy(dtype=float)) for i in picks}
    figures.save(figures.front_steps_figure(traces), directory / "figures" / "pareto_steps.png")


def warn_about(problem: Problem, directory: Path) -> None:
    """Lines on stderr for settings that run but mislead: more workers than cores, a baseline that never settles."""
    workers, cores = problem.settings.workers, os.cpu_count() or 1
    if workers > cores:
        say(directory, f"fpid: warning: workers={workers} on a machine with {cores} cores: the extra workers only "
            "share them (and each holds a copy of the problem)", sys.stderr)
    base = problem.condition_baselines[0]  # the baseline's raw metrics in the run's own condition
    if not base[STABLE]:
        say(directory, f"fpid: warning: the baseline fuzzy PID is not stable within sim.duration = "
            f"{problem.settings.sim.duration:g} s (Ts {base[TS]:.3g} s): every J is normalised "
            "by an unsettled response; lengthen sim.duration", sys.stderr)


def compile_kernels(problem: Problem) -> None:
    """Every kernel width and the traced kernel in this process, before the pool forks (a cold cache compiles here)."""
    problem.raw_metrics(np.repeat(problem.baseline[None, :], sum(BLOCKS), axis=0), conditions=1)
    problem.simulate(problem.baseline)


def run(cfg: DictConfig, directory: Path) -> pd.DataFrame:
    """Tune and compare the three controllers, write every run file into directory; metrics back."""
    directory = Path(directory)
    with compile_notice(lambda text: say(directory, f"fpid: {text}", sys.stderr)):
        problem = Problem(cfg)
        compile_kernels(problem)
    resume = bool(cfg.get("resume", False))
    if cfg.get("traces", True):
        controllers = len(CONTROLLERS) + bool(problem.scenario_index)  # a robust run adds its nominal twin
        check_disk(problem.settings.sim.samples, controllers, shutil.disk_usage(directory).free, directory)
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
    size = checkpoint_size(directory) if resume else None
    if size is not None:
        say(directory, f"fpid: resuming {directory} after batch {size[0]} ({size[1]} of {optimizer.budget} "
            "evaluations done)", sys.stderr)
    workers = problem.settings.workers
    result = tune_with_bar(problem, workers, optimizer.name, bool(cfg.get("progress", True)),
                           size[1] if size is not None else 0, checkpoint=directory, resume=resume)
    if optimizer.name in MULTI_OBJECTIVE:
        write_front(problem, result, directory, bool(cfg.get("figures", True)), eq7_optimum(cfg, workers))
    parameters = controllers(problem, result.best_theta)
    if problem.scenario_index:
        parameters[NOMINAL], nominal = tune_nominal(cfg, workers)
    names = list(parameters)
    X = np.vstack([parameters[name] for name in names])
    raw = problem.raw_metrics(X)  # every condition of every controller, simulated once
    metrics = problem.score(raw)
    metrics.insert(0, "controller", names)
    robust_text = None
    if problem.scenario_index:
        scenarios = robust.scenario_table(problem, names, raw)
        write_table(scenarios, directory / "scenarios.parquet")
        metrics["nominal_J"] = nominal.score(raw[:, :1]).J.to_numpy()  # condition 0 is the nominal problem's own
        robust_text = robust.summary(scenarios, dict(zip(names, metrics.nominal_J)))
    params = pd.DataFrame(X, columns=list(problem.names))
    params.insert(0, "controller", names)
    write_table(result.history, directory / "history.parquet")
    write_table(result.timing, directory / "timing.parquet")
    if cfg.get("traces", True) or drawing is not None:
        traces = {name: problem.simulate(parameters[name]) for name in names}
        if drawing is not None:  # the child draws while this process writes the other files
            drawing.draw(traces, result.history, problem.settings.controller.u_max,
                         captions(problem.settings, problem.stacked.commands[0]))
        if cfg.get("traces", True):
            write_traces(traces, directory / "traces.mcap")
    write_table(params, directory / "params.parquet")
    write_table(metrics, directory / "metrics.parquet")
    if drawing is not None:
        drawing.finish()
    names = console_names(problem.settings)
    say(directory, comparison_table(metrics, params, paper_condition(problem.settings), names,
                                    given_beside(problem.settings)))
    if names:
        say(directory, f"{names['pso_fuzzy_pid']}: {tuned_label(problem.settings)}; metrics.parquet and "
            "params.parquet call this row pso_fuzzy_pid (the tuned row, whichever optimizer)")
    if robust_text is not None:
        say(directory, "robust tuning (J: the aggregate over fitness.scenarios; nominal J: the run's own condition "
            "only)\n" + robust_text)
    say(directory, f"run written to {directory}")
    return metrics
