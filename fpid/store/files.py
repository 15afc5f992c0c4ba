"""Run-file basics with no heavy imports: the checkpoint's name, the errors, the atomic write, run.log."""

import os
import sys
import tempfile
from contextlib import contextmanager
from pathlib import Path

CHECKPOINT = "checkpoint.json"  # digest and size of a run's checkpoint (its batches: store.CHECKPOINT_TABLE)


class RunFileError(ValueError):
    """A run file is missing, truncated or unreadable."""


class RunWriteError(RunFileError):
    """A run file could not be written: a full disk, an unwritable or read-only folder."""


@contextmanager
def atomic_path(path: Path):
    """Yield a temporary path beside `path`; rename it onto `path` only if the block succeeds.

    An OSError (ENOSPC, EACCES, EROFS, ...) becomes RunWriteError naming the file; no temporary is left.
    """
    path = Path(path)
    temporary = None
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        handle, temporary = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
        os.close(handle)
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(temporary, 0o666 & ~umask)
        yield Path(temporary)
        os.replace(temporary, path)
    except BaseException as error:
        if temporary is not None:
            Path(temporary).unlink(missing_ok=True)
        if isinstance(error, OSError):
            raise RunWriteError(f"{path}: cannot write ({error.strerror or error})") from None
        raise


def say(directory: Path, text: str, stream=None) -> None:
    """Print text (to stdout, or stream) and append it to the run's run.log, which keeps the console's record."""
    print(text, file=stream or sys.stdout)
    log = Path(directory) / "run.log"
    try:
        with open(log, "a") as handle:
            handle.write(text + "\n")
    except OSError:  # a full disk or a removed folder: the console still has the line
        return
