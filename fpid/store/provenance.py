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

PACKAGES = ("fpid", "numpy", "scipy", "numba", "pandas", "pyarrow", "hydra-core", "mcap", "pymoo", "optuna")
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


class RunLock:
    """run.lock holding the owner's pid: a second live process is refused, a dead owner's lock is taken over."""

    def __init__(self, directory: Path):
        self.path = Path(directory) / "run.lock"

    def __enter__(self):
        self.path.parent.mkdir(parents=True, exist_ok=True)
        while True:
            try:
                handle = os.open(self.path, os.O_CREAT | os.O_EXCL | os.O_WRONLY, 0o644)
            except FileExistsError:
                owner = _owner(self.path)
                if owner is not None and owner != os.getpid() and _alive(owner):
                    raise ValueError(f"{self.path.parent}: another fpid process (pid {owner}) is running in this "
                                     "folder; wait for it, or give another hydra.run.dir") from None
                print(f"fpid: taking over {self.path} of a process that is gone (pid {owner})", file=sys.stderr)
                self.path.unlink(missing_ok=True)
                continue
            with os.fdopen(handle, "w") as stream:
                stream.write(str(os.getpid()))
            return self

    def __exit__(self, *exc):
        if _owner(self.path) == os.getpid():
            self.path.unlink(missing_ok=True)


def _owner(path: Path) -> int | None:
    """The pid written in a lock file (None if unreadable)."""
    try:
        return int(path.read_text().strip())
    except (OSError, ValueError):
        return None


def _alive(pid: int) -> bool:
    """True while a process with this pid exists."""
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True
