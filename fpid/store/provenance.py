"""run.json: which code, interpreter, packages, host and command made a run, when, and how it ended."""

import functools
import json
import os
import platform
import socket
import subprocess
import sys
import time
from importlib import metadata
from pathlib import Path

from fpid.store.files import CHECKPOINT, atomic_path

PACKAGES = ("fpid", "numpy", "scipy", "numba", "pandas", "pyarrow", "hydra-core", "mcap", "pymoo", "cma", "cmaes",
            "optuna")  # the optimizers' libraries too: their versions decide a tuned result
ROOT = Path(__file__).resolve().parents[2]  # the checkout (or, installed, the folder holding the package)


@functools.cache  # once per process: the code it loaded is the code every later run in it runs
def code_version() -> dict:
    """The git commit and whether the tree differs from it; the package version outside a git checkout."""
    try:
        commit = subprocess.run(["git", "rev-parse", "HEAD"], cwd=ROOT, capture_output=True, text=True, timeout=10)
        status = subprocess.run(["git", "status", "--porcelain", "--untracked-files=no"], cwd=ROOT,
                                capture_output=True, text=True, timeout=10)
    except (OSError, subprocess.SubprocessError):
        commit = status = None
    if commit is not None and commit.returncode == 0:
        return {"git_commit": commit.stdout.strip(), "git_dirty": bool(status.stdout.strip())}
    return {"package_version": metadata.version("fpid")}


@functools.cache
def package_versions() -> dict:
    """Installed versions of the packages that shape a result (once per process)."""
    versions = {}
    for name in PACKAGES:
        try:
            versions[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            versions[name] = None
    return versions


def command_line() -> list[str]:
    """The command as typed: `python -m fpid.run ...` for a module run with -m, else the interpreter and argv."""
    spec = getattr(sys.modules.get("__main__"), "__spec__", None)
    if spec is not None and spec.name and not spec.name.endswith("__main__"):
        return ["python", "-m", spec.name, *sys.argv[1:]]
    return [sys.executable, *sys.argv]


def previous_segments(path: Path) -> tuple[str | None, float, list[str]]:
    """An unfinished run's first start, its summed wall time (s) and its earlier segments' starts, from run.json.

    A run.json beside a checkpoint is this run's own earlier segment (a fresh or overwritten folder has neither).
    """
    if not (path.parent / CHECKPOINT).is_file():
        return None, 0.0, []
    try:
        earlier = json.loads(path.read_text())
    except (OSError, ValueError):
        return None, 0.0, []
    if not isinstance(earlier, dict) or not earlier.get("start"):
        return None, 0.0, []
    segments = list(earlier.get("segment_starts") or [earlier["start"]])
    return earlier["start"], float(earlier.get("wall_s") or 0.0), segments


class RunRecord:
    """run.json of one run: written when it starts (status running) and again when it ends.

    A resumed run keeps its first start, sums the wall time of its segments and lists each segment's start.
    """

    def __init__(self, directory: Path, overrides: list[str]):
        self.path = Path(directory) / "run.json"
        self.started = time.time()
        first, self.earlier_wall, segments = previous_segments(self.path)
        self.record = {"status": "running", "start": first or _stamp(self.started), "end": None, "wall_s": None,
                       "segment_starts": [*segments, _stamp(self.started)],
                       "command": command_line(), "executable": sys.executable, "overrides": list(overrides),
                       **code_version(), "python": platform.python_version(), "packages": dict(package_versions()),
                       "host": socket.gethostname(), "pid": os.getpid()}
        self._write()

    def finish(self, status: str) -> None:
        """Record the end: complete, interrupted or failed; wall_s summed over every segment."""
        ended = time.time()
        self.record.update(status=status, end=_stamp(ended),
                           wall_s=round(self.earlier_wall + ended - self.started, 3))
        self._write()

    def _write(self) -> None:
        with atomic_path(self.path) as temporary:
            Path(temporary).write_text(json.dumps(self.record, indent=2))


def _stamp(seconds: float) -> str:
    """A local ISO 8601 time with its UTC offset."""
    return time.strftime("%Y-%m-%dT%H:%M:%S%z", time.localtime(seconds))


class FolderInUse(ValueError):
    """Another live fpid process holds the folder's run.lock."""


class RunLock:
    """run.lock holding the owner's pid and start time: a second live run is refused, a dead owner's lock taken over.

    The start time tells a live owner from an unrelated process that got its pid after the owner died.
    """

    def __init__(self, directory: Path):
        self.path = Path(directory) / "run.lock"

    def __enter__(self):
        self.path.parent.mkdir(parents=True, exist_ok=True)
        while True:
            try:
                handle = os.open(self.path, os.O_CREAT | os.O_EXCL | os.O_WRONLY, 0o644)
            except FileExistsError:
                owner = lock_owner(self.path)
                if owner is not None and owner != os.getpid():
                    raise FolderInUse(f"{self.path.parent}: another fpid process (pid {owner}) is running in this "
                                     "folder; wait for it, or give another hydra.run.dir") from None
                print(f"fpid: taking over {self.path} of a process that is gone", file=sys.stderr)
                self.path.unlink(missing_ok=True)
                continue
            with os.fdopen(handle, "w") as stream:
                stream.write(f"{os.getpid()} {process_start(os.getpid())}")
            return self

    def __exit__(self, *exc):
        if _recorded(self.path)[0] == os.getpid():
            self.path.unlink(missing_ok=True)


def process_start(pid: int) -> int | None:
    """When a process started (clock ticks after boot, /proc/PID/stat field 22), or None if it does not exist."""
    try:
        fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    except (OSError, IndexError):
        return None
    return int(fields[19]) if fields[0] != "Z" else None


def _recorded(path: Path) -> tuple[int | None, int | None]:
    """The (pid, start time) a lock file holds; start time None in a lock of an older fpid (pid only)."""
    try:
        parts = path.read_text().split()
        return int(parts[0]), (int(parts[1]) if len(parts) > 1 and parts[1] != "None" else None)
    except (OSError, ValueError, IndexError):
        return None, None


def lock_owner(path: Path) -> int | None:
    """The pid of the live fpid process holding a lock file, or None when the lock is stale (or absent)."""
    pid, started = _recorded(path)
    if pid is None or process_start(pid) is None:
        return None
    if started is not None:
        return pid if process_start(pid) == started else None
    try:  # an older lock: the pid's command line must be an fpid run
        command = Path(f"/proc/{pid}/cmdline").read_bytes().replace(b"\0", b" ")
    except OSError:
        return None
    return pid if b"fpid" in command else None
