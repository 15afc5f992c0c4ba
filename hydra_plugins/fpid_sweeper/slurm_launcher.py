"""hydra/launcher=slurm: hydra-submitit-launcher's SLURM launcher with a parent that can be stopped.

The stock launcher waits in `[job.results()[0] for job in jobs]`: submitit's sleep(1) loops, with
sacct polled at 2, 4, 8 ... s and then every 600 s, and the first job without a result (scancel,
timeout) raised as a traceback while later jobs still run. This launcher waits itself: SIGINT and
SIGTERM (handled even when the parent was started with SIGINT ignored, as `cmd &` in a script does)
cancel the unfinished jobs (each writes its checkpoint as fpid stops it), print the resume line and
exit 130 within a second; sacct is asked every `poll_s`; a job that ends without a result is named
in one line with the resume line once every other job has ended.
"""

import json
import signal
import subprocess
import sys
import time
from dataclasses import dataclass
from pathlib import Path

try:
    from hydra.core.config_store import ConfigStore

    from hydra_plugins.hydra_submitit_launcher.config import SlurmQueueConf
    from hydra_plugins.hydra_submitit_launcher.submitit_launcher import SlurmLauncher
except ImportError:  # the cluster extra is not installed: no SLURM launcher
    SlurmLauncher = None

# SLURM states of a job stopped from outside: its checkpoint resumes it
RESUMABLE = ("CANCELLED", "TIMEOUT", "PREEMPTED", "NODE_FAIL", "REQUEUED")
GRACE_S = 5.0  # a COMPLETED job's result pickle may reach a shared file system this much later


class _Stop(Exception):
    """SIGINT or SIGTERM reached the waiting parent."""


def _raise_stop(signum, frame):
    for sig in (signal.SIGINT, signal.SIGTERM):  # a second Ctrl-C while cancelling is not a traceback
        signal.signal(sig, signal.SIG_IGN)
    raise _Stop(signal.Signals(signum).name)


if SlurmLauncher is not None:

    @dataclass
    class FpidSlurmConf(SlurmQueueConf):
        _target_: str = "hydra_plugins.fpid_sweeper.slurm_launcher.FpidSlurmLauncher"
        poll_s: float = 15.0             # sacct at least this often while waiting
        cancel_on_interrupt: bool = True  # Ctrl-C / SIGTERM of the parent scancels the unfinished jobs

    ConfigStore.instance().store(group="hydra/launcher", name="fpid_slurm", node=FpidSlurmConf, provider="fpid")

    class FpidSlurmLauncher(SlurmLauncher):
        """SlurmLauncher whose waiting parent stops on SIGINT/SIGTERM and reports jobs lost to scancel."""

        def __init__(self, poll_s: float = 15.0, cancel_on_interrupt: bool = True, **params) -> None:
            super().__init__(**params)
            self.poll_s = float(poll_s)
            self.cancel_on_interrupt = bool(cancel_on_interrupt)

        def checkpoint(self, sweep_overrides, *args, **kwargs):
            """What submitit requeues on preemption (USR2): the same job with resume=true, from its checkpoint."""
            import submitit

            from fpid.app.sweep_resume import without_resume

            return submitit.helpers.DelayedSubmission(self, without_resume(sweep_overrides) + ["resume=true"],
                                                      *args, **kwargs)

        def launch(self, job_overrides, initial_job_idx):
            """Submit as the stock launcher does (its own code, with map_array captured), then wait here."""
            import submitit

            submitted = []
            original = submitit.AutoExecutor.map_array

            def capture(executor, fn, *iterables):
                jobs = original(executor, fn, *iterables)
                submitted.extend(jobs)
                return []  # the stock launcher's blocking `[j.results()[0] for j in jobs]` gets nothing to wait on

            own = "map_array" in vars(submitit.AutoExecutor)
            submitit.AutoExecutor.map_array = capture
            try:
                super().launch(job_overrides, initial_job_idx)
            finally:
                if own:
                    submitit.AutoExecutor.map_array = original
                else:
                    del submitit.AutoExecutor.map_array
            return self._wait(submitted, Path(str(self.config.hydra.sweep.dir)), initial_job_idx)

        def _wait(self, jobs, sweep_dir: Path, first: int):
            previous = {sig: signal.signal(sig, _raise_stop) for sig in (signal.SIGINT, signal.SIGTERM)}
            try:
                watcher = jobs[0].watcher
                last = float("-inf")
                while True:
                    if time.monotonic() - last >= self.poll_s:
                        watcher.update()
                        last = time.monotonic()
                    if all(self._ended(job) for job in jobs):
                        break
                    time.sleep(0.2)
            except _Stop as stop:
                self._stop(jobs, sweep_dir, str(stop))
            finally:
                for sig, handler in previous.items():
                    signal.signal(sig, handler)
            return self._collect(jobs, sweep_dir, first)

        @staticmethod
        def _ended(job) -> bool:
            return job.paths.result_pickle.exists() or job.watcher.is_done(job.job_id, mode="cache")

        def _stop(self, jobs, sweep_dir: Path, name: str) -> None:
            unfinished = [job.job_id for job in jobs if not self._ended(job)]
            resume = (f"repeat the same multirun command with hydra.sweep.dir={sweep_dir} resume=true: complete "
                      f"jobs are skipped, the others resume from their checkpoints")
            if unfinished and self.cancel_on_interrupt:
                subprocess.run(["scancel", *unfinished], check=False, timeout=30)
                what = (f"cancelled its {len(unfinished)} unfinished SLURM jobs (scancel {' '.join(unfinished)}), "
                        f"each writes its checkpoint as it stops; ")
            elif unfinished:
                what = (f"left its {len(unfinished)} unfinished SLURM jobs running ({' '.join(unfinished)}): once "
                        f"squeue no longer lists them, ")
            else:
                what = ""
            print(f"\nfpid: sweep interrupted ({name}); {what}{resume}", file=sys.stderr, flush=True)
            sys.exit(130)

        def _collect(self, jobs, sweep_dir: Path, first: int):
            returns, lost = [], []
            for number, job in enumerate(jobs, start=first):
                state = job.watcher.get_state(job.job_id, mode="cache")
                deadline = time.monotonic() + (GRACE_S if state.startswith("COMPLETED") else 0)
                while not job.paths.result_pickle.exists() and time.monotonic() < deadline:
                    time.sleep(0.2)
                if job.paths.result_pickle.exists():
                    returns.append(job.results()[0])  # a Python error inside the job is raised as before
                else:
                    lost.append((number, job.job_id, state))
            if not lost:
                return returns
            resumable = all(state.split()[0] in RESUMABLE for _, _, state in lost)
            for number, job_id, state in lost:
                record = sweep_dir / str(number) / "run.json"
                try:
                    status = json.loads(record.read_text()).get("status", "?")
                except (OSError, ValueError):
                    status = "missing"
                print(f"fpid: sweep job {number} (SLURM job {job_id}) ended {state} without a result; "
                      f"its run.json says {status}", file=sys.stderr)
            print(f"fpid: sweep incomplete; repeat the same multirun command with hydra.sweep.dir={sweep_dir} "
                  f"resume=true: complete jobs are skipped, the others resume from their checkpoints",
                  file=sys.stderr, flush=True)
            sys.exit(130 if resumable else 1)
