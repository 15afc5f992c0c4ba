"""Optuna's TPE through Study.ask/tell; an RDB storage lets several processes share one study."""

import os
import socket
import sys
import time

import numpy as np

from fpid.settings.digest import settings_digest
from fpid.store.provenance import process_start
from fpid.tuning.optimizers.base import library_seed

OWNER = "fpid_owner"  # a trial's user attribute in a shared storage: "host pid start" of the process evaluating it


def open_storage(url: str | None, attempts: int = 20):
    """Optuna's RDB storage at url (None: in memory); processes that start together may race to create its tables."""
    import optuna
    from sqlalchemy.exc import SQLAlchemyError

    if url is None:
        return None
    engine = {"connect_args": {"timeout": 60}} if url.startswith("sqlite") else {}
    for attempt in range(attempts):
        try:
            return optuna.storages.RDBStorage(url, engine_kwargs=engine)
        except SQLAlchemyError:  # a table or version row created by another process meanwhile
            if attempt == attempts - 1:
                raise
            time.sleep(0.1 * (attempt + 1))


def owner() -> str:
    """This process as a trial's owner: host, pid and start time."""
    return f"{socket.gethostname()} {os.getpid()} {process_start(os.getpid())}"


def fail_orphans(study) -> int:
    """Mark FAIL the RUNNING trials whose owner, a process of this host, is gone; how many.

    A killed process leaves its asked trials RUNNING, which a constant liar counts as pending for ever.
    Trials owned on another host are left alone: their process cannot be seen from here.
    """
    import optuna

    failed = 0
    for trial in study.get_trials(deepcopy=False, states=(optuna.trial.TrialState.RUNNING,)):
        host, pid, started = (str(trial.user_attrs.get(OWNER, "")).split() + [None, None, None])[:3]
        if host != socket.gethostname() or not str(pid).isdigit():
            continue
        if str(process_start(int(pid))) != started:
            study.tell(trial.number, state=optuna.trial.TrialState.FAIL)
            failed += 1
    return failed


def _violation(trial) -> tuple[float]:
    """Optuna constraints_func: the violation stored on the trial (feasible when <= 0)."""
    return (trial.user_attrs["violation"],)


class TreeParzen:
    """TPE, batch_size trials asked at a time; replayable unless the study lives in a shared storage."""

    def __init__(self, problem, settings, generator):
        import optuna

        optuna.logging.set_verbosity(optuna.logging.WARNING)
        o = settings.options
        self.names = problem.names
        self.batch = o.batch_size
        self.constrained = settings.constraints == "feasibility_first"
        self.replayable = o.storage is None
        sampler = optuna.samplers.TPESampler(seed=library_seed(generator), n_startup_trials=o.startup_trials,
                                             multivariate=o.multivariate, constant_liar=o.constant_liar,
                                             constraints_func=_violation if self.constrained else None)
        name = o.study_name or f"fpid-{settings_digest(problem.settings)[:16]}"
        self.study = optuna.create_study(storage=open_storage(o.storage), study_name=name, sampler=sampler,
                                         direction="minimize", load_if_exists=True)
        self.distributions = {key: optuna.distributions.FloatDistribution(float(lo), float(hi))
                              for key, (lo, hi) in zip(self.names, problem.bounds)}
        if not self.replayable:
            failed = fail_orphans(self.study)
            if failed:
                print(f"fpid: {failed} trials of study {name} were left running by a process that is gone: marked "
                      "failed", file=sys.stderr)
        if o.include_baseline and not self.study.trials:
            lower, upper = problem.bounds.T
            self.study.enqueue_trial(dict(zip(self.names, map(float, np.clip(problem.baseline, lower, upper)))))
        self.trials = []
        self.owner = owner()

    def ask(self) -> np.ndarray:
        """batch_size new trials' parameters (n, 6)."""
        self.trials = [self.study.ask(self.distributions) if self.replayable else self.owned_trial()
                       for _ in range(self.batch)]
        return np.array([[trial.params[key] for key in self.names] for trial in self.trials], dtype=float)

    def owned_trial(self):
        """One asked trial of a shared storage, its owner recorded before the sampler chooses its parameters.

        Optuna's ask(distributions) creates the RUNNING trial, then samples (tens of ms for TPE): an owner set after it
        would leave that long a window in which a killed process's trial has none. Here the window is the trial's
        creation and one write (a few ms); the parameters are the same as ask(distributions) would choose.
        """
        trial = self.study.ask()
        trial.set_user_attr(OWNER, self.owner)
        for key, distribution in self.distributions.items():
            trial.suggest_float(key, distribution.low, distribution.high)
        return trial

    def tell(self, scored) -> None:
        """Complete the asked trials with J, or with the objective and the violation as a constraint."""
        for trial, J, excess, value in zip(self.trials, scored["J"], scored["violation"], scored["objective"]):
            if self.constrained:
                trial.set_user_attr("violation", float(excess))
                self.study.tell(trial, float(value))
            else:
                self.study.tell(trial, float(J))
