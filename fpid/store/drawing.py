"""Run figures drawn by a forked child: matplotlib loads and the fuzzy layer's figures render while the run tunes."""

import logging
import multiprocessing
import os
import signal
import threading
from pathlib import Path

from fpid.processes import die_with_parent
from fpid.store.files import RunFileError


def _child(directory: Path, connection) -> None:
    """Load matplotlib, render what needs no result, then wait for the result and write every figure."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # Ctrl-C is the parent's
    signal.signal(signal.SIGTERM, signal.SIG_DFL)
    die_with_parent(os.getppid())
    logging.getLogger("matplotlib").setLevel(logging.WARNING)  # no 'generated new fontManager' over the bar, in run.log
    from fpid.store import figures

    rendered = figures.fuzzy_layer_png()
    try:
        traces, history, u_max, captions = connection.recv()
    except EOFError:  # the run ended without a result: nothing is written
        return
    figures.write_figures(directory, traces, history, u_max, captions, rendered)


class FigureWorker:
    """Start drawing at the start of a run (before the pool forks); draw(), then finish() or cancel()."""

    def __init__(self, directory: Path):
        self.directory = Path(directory)
        self.process = None
        self.sending = None
        if "fork" not in multiprocessing.get_all_start_methods():
            return  # draw() then draws in this process
        context = multiprocessing.get_context("fork")
        receiver, self.sender = context.Pipe(duplex=False)
        self.process = context.Process(target=_child, args=(self.directory, receiver), daemon=True)
        self.process.start()
        receiver.close()

    def draw(self, traces: dict, history, u_max: float, captions) -> None:
        """Hand the result and its captions (store.captions.Captions) to the child (or draw it here without fork)."""
        if self.process is None:
            from fpid.store import figures

            figures.write_figures(self.directory, traces, history, u_max, captions)
            return
        self.sending = threading.Thread(target=self._send, args=((traces, history, u_max, captions),), daemon=True)
        self.sending.start()  # the child may still be rendering: do not wait for it to read

    def _send(self, payload) -> None:
        """Pickle the result into the pipe, then close it; a child already gone (a signal to the group) is finish's."""
        try:
            self.sender.send(payload)
        except (BrokenPipeError, ConnectionResetError):
            pass
        finally:
            self.sender.close()

    def finish(self) -> None:
        """Wait for the figures; RunFileError when the child failed (its traceback is on stderr)."""
        if self.process is None:
            return
        self.sending.join()
        self.process.join()
        code = self.process.exitcode
        if code is not None and code < 0:
            raise RunFileError(f"{self.directory / 'figures'}: the child drawing them was stopped by "
                               f"{signal.Signals(-code).name}")
        if code != 0:
            raise RunFileError(f"{self.directory / 'figures'}: drawing failed in the child process (exit code "
                               f"{code}; its traceback is above)")

    def cancel(self) -> None:
        """Stop the child without writing anything."""
        if self.process is not None and self.process.is_alive():
            self.process.terminate()
            self.process.join()
            if self.sending is None:
                self.sender.close()
