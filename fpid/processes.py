"""Child processes that end with their parent (Linux prctl), for the worker pool and the figure child."""

import ctypes
import os
import signal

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
