"""Child processes that end with their parent (Linux prctl, a watchdog), for the pool, the figure child, sweep jobs."""

import ctypes
import os
import signal
import threading
import time

PR_SET_PDEATHSIG = 1  # Linux prctl option: a signal for this process when its parent dies


def die_with_parent(parent: int) -> None:
    """Ask Linux for SIGTERM when the parent dies, whatever kills it (SIGKILL, the OOM killer); elsewhere a no-op."""
    try:
        libc = ctypes.CDLL(None, use_errno=True)
        libc.prctl(PR_SET_PDEATHSIG, signal.SIGTERM)
    except (OSError, AttributeError):
        return
    if os.getppid() != parent:  # the parent died before the request took effect
        os._exit(1)


WATCHED: set[int] = set()  # parents this process already watches


def exit_after_parent(parent: int, grace_s: float = 3.0, poll_s: float = 0.5) -> None:
    """A daemon thread that ends this process grace_s after its parent is gone (once per parent).

    For a launcher's worker (loky), which goes back to waiting for its next job: the parent-death signal reaches the
    job running then, which saves its checkpoint in the grace time; this ends the worker whatever its state.
    """
    if parent in WATCHED:
        return
    WATCHED.add(parent)

    def watch():
        while os.getppid() == parent:
            time.sleep(poll_s)
        time.sleep(grace_s)
        os._exit(130)

    threading.Thread(target=watch, name="exit-after-parent", daemon=True).start()
