"""The Hydra app behind `python -m fpid.run`: validate, run one job, turn bad input or an interrupt into one line."""

import atexit
import logging
import multiprocessing
import os
import re
import shutil
import signal
import sys
import traceback
from pathlib import Path

import hydra
from hydra.core.hydra_config import HydraConfig
from hydra.errors import HydraException
from hydra.types import RunMode
from omegaconf import DictConfig

from fpid.app import sweep_resume, sweep_signals
from fpid.app.preflight import FOUND, check_experiment, check_folder
from fpid.processes import die_with_parent, exit_after_parent
from fpid.settings.digest import check_same_settings
from fpid.settings.known import unknown_key_error
from fpid.settings.location import CONFIG_DIR
from fpid.settings.renamed import renamed_key
from fpid.settings.settings import Settings
from fpid.store.checkpoint import read_checkpoint
from fpid.store.files import CHECKPOINT, RunFileError, say
from fpid.store.provenance import FolderInUse, RunLock, RunRecord
from fpid.tuning.pool import WorkerError


class Interrupted(Exception):
    """SIGINT or SIGTERM arrived during a run."""


class Refused(Exception):
    """A resume that cannot go on, found before the run wrote anything: the folder is left as it was."""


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


def check_resume(directory: Path, settings: Settings) -> None:
    """Refused unless the folder's checkpoint is intact (checksum) and was written with these settings."""
    try:
        saved = read_checkpoint(directory)
        check_same_settings(saved.note, settings, directory / CHECKPOINT)
    except (ValueError, RunFileError) as error:
        raise Refused(str(error)) from None


def remove_temporaries(directory: Path) -> None:
    """The run's own half-written files (.NAME.*.tmp) that a killed process left; the lock says none is writing."""
    for path in Path(directory).rglob(".*.tmp"):
        path.unlink(missing_ok=True)


def put_back_hydra_files(directory: Path, sweep_dir: Path | None) -> None:
    """The .hydra files a refused resume found, written back over the ones Hydra wrote for it."""
    if sweep_dir is not None:
        found = sweep_resume.snapshot_of(directory, sweep_dir)
        if found is not None:
            sweep_resume.put_back(directory, found)
    elif directory.resolve() in FOUND:
        sweep_resume.put_back(directory, *FOUND[directory.resolve()])


def hydra_error(error: Exception) -> str:
    """Hydra's composition error in one line; an override of a key no config has, with the nearest known key."""
    text = str(error).strip()
    missing = re.match(r"Could not override '([^']+)'", text)
    if missing:
        return str(unknown_key_error([missing.group(1)], []))
    text = text.split("\nConfig search path", 1)[0]  # Hydra lists its search path after the choices it has
    return " ".join(line.strip() for line in text.splitlines() if line.strip())


def end_without_teardown(status: int = 0) -> None:
    """Exit with status once Hydra returned: exit handlers run; module teardown (0.3-2 s), idle joblib workers not."""
    loky = sys.modules.get("joblib.externals.loky.reusable_executor")
    executor = getattr(loky, "_executor", None)
    if executor is not None:  # the joblib launcher's workers have finished their jobs: stop them now
        executor.shutdown(wait=True, kill_workers=True)
    atexit._run_exitfuncs()  # joblib's and multiprocessing's clean-ups, flushed logs
    logging.shutdown()
    for stream in (sys.stdout, sys.stderr):
        try:
            stream.flush()
        except (OSError, ValueError):  # a closed pipe (`| head`) or stream: nothing more to show
            pass
    os._exit(status)


def interrupt_message(directory: Path, name: str, sweep_dir: Path | None = None) -> str:
    """What an interrupt leaves: how to resume from the checkpoint, or that there is nothing to resume."""
    checkpoint = directory / CHECKPOINT
    if sweep_dir is not None:
        return (f"sweep interrupted ({name}) in job {directory.name}; repeat the same multirun command with "
                f"hydra.sweep.dir={sweep_dir} resume=true: complete jobs are skipped, this one resumes"
                + (" from its checkpoint" if checkpoint.is_file() else ""))
    if checkpoint.is_file():
        return (f"interrupted ({name}); the last completed batch is in {checkpoint}.\nfpid: continue with the "
                f"same overrides plus hydra.run.dir={directory} resume=true")
    return f"interrupted ({name}) before the first batch completed: nothing to resume; start the run again"


@hydra.main(version_base="1.3", config_path=str(CONFIG_DIR), config_name="config")
def main(cfg: DictConfig) -> None:
    """Entry point: validate, run, and turn bad input or an interrupt into one clear line."""
    hydra_config = HydraConfig.get()
    directory = Path(hydra_config.runtime.output_dir)
    debug = cfg.get("debug", False) is True  # the settings refuse anything but true or false
    resume = cfg.get("resume", False) is True
    overrides = list(hydra_config.overrides.task)
    sweep_dir = Path(hydra_config.sweep.dir) if hydra_config.mode == RunMode.MULTIRUN else None
    previous = {sig: signal.signal(sig, _raise_interrupt) for sig in (signal.SIGINT, signal.SIGTERM)}
    if multiprocessing.parent_process() is not None:  # a job in a launcher's worker (loky): end with the sweep
        die_with_parent(os.getppid())  # the job: SIGTERM, so it saves its checkpoint
        exit_after_parent(os.getppid())  # the worker, whatever it does then (an idle one waits on its queue for ever)
    record = None
    try:
        settings = Settings.parse(cfg)
        if resume and sweep_dir is not None:
            if sweep_resume.skip_if_complete(directory, sweep_dir, overrides):
                print(f"fpid: {directory}: complete, skipped (resume)")
                return
            if not (directory / CHECKPOINT).is_file():  # a job the interrupted sweep never reached
                cfg.resume = resume = False
        with RunLock(directory):
            if resume:
                check_resume(directory, settings)
                remove_temporaries(directory)
            record = RunRecord(directory, overrides)
            from fpid.app.job import run  # numba, pandas, matplotlib's child: only where a job runs

            run(cfg, directory)
            record.finish("complete")
    except (Refused, FolderInUse) as error:  # nothing written: no run.log line or run.json change; .hydra put back
        put_back_hydra_files(directory, sweep_dir)
        print(f"fpid: error: {error}", file=sys.stderr)
        sys.exit(2)
    except (ValueError, RunFileError) as error:
        if debug:
            traceback.print_exc()
        say(directory, f"fpid: error: {error}", sys.stderr)
        _end(record, "failed", directory, resume)
        sys.exit(2)
    except WorkerError as error:
        say(directory, f"fpid: error: {error}; resume with hydra.run.dir={directory} resume=true", sys.stderr)
        _end(record, "failed", directory, keep=True)
        sys.exit(1)
    except (Interrupted, KeyboardInterrupt) as error:
        say(directory, f"\nfpid: {interrupt_message(directory, str(error) or 'SIGINT', sweep_dir)}", sys.stderr)
        _end(record, "interrupted", directory, resume or (directory / CHECKPOINT).is_file())
        if multiprocessing.parent_process() is not None:  # a launcher's worker: it must not take the next job
            end_without_teardown(130)
        sys.exit(130)
    finally:
        for sig, handler in previous.items():
            signal.signal(sig, handler)


def entry() -> None:
    """`python -m fpid.run`: refuse moved keys and used folders before Hydra writes anything, then run and exit."""
    refused = renamed_key(sys.argv[1:]) or check_experiment(sys.argv[1:]) or check_folder(sys.argv[1:])
    if refused:
        print(f"fpid: error: {refused}", file=sys.stderr)
        sys.exit(2)
    os.environ["HYDRA_FULL_ERROR"] = "1"  # Hydra's errors reach us, to be said in one line
    try:
        main()
        status = 0
    except HydraException as error:  # composition: an unknown key, a missing config, a bad override
        print(f"fpid: error: {hydra_error(error)}", file=sys.stderr)
        status = 2
    except SystemExit as leaving:  # a run's exit code, or Hydra's
        status = leaving.code if isinstance(leaving.code, int) else (0 if leaving.code is None else 1)
        if isinstance(leaving.code, str):
            print(leaving.code, file=sys.stderr)
    except sweep_signals.SweepInterrupted as interrupt:  # a sweep's parent: its jobs stopped, their checkpoints kept
        print(f"\nfpid: {interrupt.message()}", file=sys.stderr)
        status = 130
    except KeyboardInterrupt:  # between a sweep's jobs, outside any run's own handler
        print("\nfpid: interrupted between jobs; repeat the same command with resume=true (and the same "
              "hydra.sweep.dir) to go on", file=sys.stderr)
        status = 130
    end_without_teardown(status)
