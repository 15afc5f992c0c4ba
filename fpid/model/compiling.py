"""Noticing numba's compilations: a cold cache costs about 20 s the first time, which should not pass in silence."""

import time
from collections.abc import Callable
from contextlib import contextmanager

from numba.core import event

COMPILING = "compiling the kernel (first run only)…"


class CompileNotice(event.Listener):
    """Calls say(COMPILING) at the first compilation it sees (numba compiles only what its cache lacks)."""

    def __init__(self, say: Callable[[str], None]):
        self.say = say
        self.started = None

    def on_start(self, event) -> None:
        """The first compilation: say so before the silence it costs."""
        if self.started is None:
            self.started = time.perf_counter()
            self.say(COMPILING)

    def on_end(self, event) -> None:
        """Nothing to say until every kernel is compiled."""


@contextmanager
def compile_notice(say: Callable[[str], None]):
    """Within the block the first numba compilation is announced through say; after it, how long compiling took."""
    notice = CompileNotice(say)
    with event.install_listener("numba:compile", notice):
        yield
    if notice.started is not None:
        say(f"compiled in {time.perf_counter() - notice.started:.0f} s; later runs load it from numba's cache")
