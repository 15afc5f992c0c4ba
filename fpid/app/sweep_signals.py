"""A sweep's parent on SIGINT or SIGTERM: stop the processes running its jobs, say how to resume, exit 130.

The basic launcher runs jobs in this process, each with its own handler (it resumes from its checkpoint).
The joblib launcher runs them in loky workers, which the parent's death alone would leave running: the
parent asks them to stop (each job saves its checkpoint and says it was interrupted), then kills what is left.
"""

import os
import signal
import time
from pathlib import Path

STOP_SECONDS = 1.5  # the jobs' time to save their checkpoints before they are killed


class SweepInterrupted(Exception):
    """SIGINT or SIGTERM reached a sweep's parent process."""

    def __init__(self, name: str, sweep_dir: Path):
        super().__init__(name)
        self.sweep_dir = sweep_dir

    def message(self) -> str:
        """The resume line."""
        return (f"sweep interrupted ({self}); repeat the same multirun command with hydra.sweep.dir={self.sweep_dir} "
                "resume=true: complete jobs are skipped, interrupted ones resume from their checkpoints")


def install(sweep_dir: Path) -> None:
    """Make SIGINT and SIGTERM in this (the parent) process stop the sweep's job processes, then the sweep."""
    def stop(signum, frame):
        stop_children()  # before the launcher hears of it: joblib would kill its workers before they save
        raise SweepInterrupted(signal.Signals(signum).name, Path(sweep_dir))

    for signum in (signal.SIGINT, signal.SIGTERM):
        signal.signal(signum, stop)


def children(pid: int) -> dict[int, bool]:
    """A process's living children (from /proc): pid -> whether it is a resource tracker (which ignores SIGTERM)."""
    found = {}
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit():
            try:
                fields = (entry / "stat").read_text().rsplit(")", 1)[1].split()
                command = (entry / "cmdline").read_bytes()
            except OSError:
                continue
            if int(fields[1]) == pid and fields[0] != "Z":
                found[int(entry.name)] = b"resource_tracker" in command
    return found


def _signal(pids, signum) -> None:
    """Send signum to each pid that still exists."""
    for pid in pids:
        try:
            os.kill(pid, signum)
        except ProcessLookupError:
            pass


def stop_children() -> None:
    """SIGTERM this process's job processes, wait up to STOP_SECONDS for them to end, SIGKILL the rest.

    Resource trackers are left alone: they end by themselves when this process has exited.
    """
    def jobs():
        return [pid for pid, tracker in children(os.getpid()).items() if not tracker]

    found = jobs()
    _signal(found, signal.SIGTERM)
    deadline = time.monotonic() + STOP_SECONDS
    while time.monotonic() < deadline and set(found) & set(jobs()):
        time.sleep(0.05)
    _signal(jobs(), signal.SIGKILL)
