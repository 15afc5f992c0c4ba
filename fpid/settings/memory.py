"""The memory a run needs (all its processes), from costs measured per process and per sample, and its guard.

Measured here (python -m fpid.run +experiment=paper, the sum of each process's peak resident memory,
VmHWM, at sim.duration 30 and 300 s): a process of the run starts at 130-265 MB (Python, numpy, numba,
pandas; matplotlib in the figure child) and grows linearly with the samples. The coefficients below are
those measurements rounded up, times a margin; tests/test_memory.py checks that the estimate bounds the
measured peak and stays within twice it, at two durations.
"""

import os

from fpid.settings.values import number

MARGIN = 1.15  # over the measured costs: other machines, other library versions
PARENT = 265e6  # bytes: the run's own process before any sample
WORKER = 132e6  # bytes: each pool worker (forked: shared pages count once per process in VmHWM)
FIGURES = 172e6  # bytes: the child that draws the figures
PER_CONDITION = 30.0  # bytes per sample and condition, in the parent and in each worker: command, reference, ...
PER_TRACE = 290.0  # bytes per sample in the parent when traces are simulated (for traces.mcap or the figures)
PER_MCAP = 430.0  # bytes per sample in the parent writing traces.mcap
PER_FIGURE_PARENT = 510.0  # bytes per sample in the parent sending the traces to the figure child
PER_FIGURE_CHILD = 612.0  # bytes per sample in the figure child
PER_EVALUATION = 600.0  # bytes per evaluation of the budget: the history's columns, kept in three copies
MCAP_BYTES = 80.0  # bytes of traces.mcap per sample and controller


def memory_estimate(samples: int, conditions: int, workers: int, budget: int, figures: bool, traces: bool) -> float:
    """Bytes a run's processes hold at their peaks, summed (an upper bound of the run's peak at any moment)."""
    pool = workers if workers > 1 else 0
    parent = (PARENT + samples * (PER_CONDITION * conditions + PER_TRACE * (traces or figures) + PER_MCAP * traces
                                  + PER_FIGURE_PARENT * figures) + PER_EVALUATION * budget)
    children = pool * (WORKER + samples * PER_CONDITION * conditions) + figures * (FIGURES + samples * PER_FIGURE_CHILD)
    return MARGIN * (parent + children)


def memory_limit(limit_gb) -> float:
    """memory_limit_gb in bytes (null: half this machine's RAM); ValueError naming the key."""
    if limit_gb is None:
        return 0.5 * os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES")
    return number({"memory_limit_gb": limit_gb}, "memory_limit_gb", "", above=0.0) * 1e9


def check_memory(samples: int, conditions: int, workers: int, budget: int, figures: bool, traces: bool,
                 limit_gb) -> None:
    """ValueError naming what makes the run too large when its estimate exceeds memory_limit_gb."""
    limit = memory_limit(limit_gb)
    estimate = memory_estimate(samples, conditions, workers, budget, figures, traces)
    if estimate <= limit:
        return
    history = MARGIN * PER_EVALUATION * budget
    key = "optimizer.budget" if history > estimate / 2 else "sim.duration / sim.dt"
    cause = (f"{budget:,} evaluations' history" if key == "optimizer.budget" else
             f"{samples:,} samples x {conditions} conditions with {workers} workers"
             f"{', figures' if figures else ''}{', traces' if traces else ''}")
    raise ValueError(f"{key}: {cause} need about {estimate / 1e9:.3g} GB, above memory_limit_gb = {limit / 1e9:.3g} "
                     "GB; shorten sim.duration, widen sim.dt, lower the budget, turn figures or traces off, or "
                     "raise memory_limit_gb on purpose")


def check_disk(samples: int, controllers: int, free: float, where) -> None:
    """ValueError naming traces when traces.mcap would not fit in the free space of the run folder's disk."""
    needed = MCAP_BYTES * samples * controllers
    if needed > free:
        raise ValueError(f"traces: traces.mcap needs about {needed / 1e9:.3g} GB ({samples:,} samples x {controllers} "
                         f"controllers), the disk holding {where} has {free / 1e9:.3g} GB free; traces=false skips it")
