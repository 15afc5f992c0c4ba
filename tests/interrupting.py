"""Interrupting a tuning run from its progress callback, and the resume that must continue it bit for bit."""

from pathlib import Path

import pytest

import fpid
from fpid import store


class Stop(Exception):
    """Raised by a progress callback to interrupt a run."""


def stop_after(count: int):
    """An on_batch callback that stops the run once count evaluations are done."""
    def callback(evaluations, best):
        if evaluations >= count:
            raise Stop
    return callback


def interrupted_then_resumed(cfg, folder: Path, count: int):
    """The run straight through, the run resumed after a stop at count evaluations, and the evaluations saved."""
    straight = fpid.tune(cfg)
    with pytest.raises(Stop):
        fpid.tune(cfg, checkpoint=folder, on_batch=stop_after(count))
    saved = sum(len(batch) for batch in store.read_checkpoint(folder).batches)
    return straight, fpid.tune(cfg, checkpoint=folder, resume=True), saved
