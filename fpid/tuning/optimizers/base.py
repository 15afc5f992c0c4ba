"""What every optimizer adapter is: built from (problem, settings, generator), then ask() and tell(scored)."""

from typing import Protocol

import numpy as np


class Optimizer(Protocol):
    """An ask/tell optimizer the tuning loop drives; `replayable`: a resume rebuilds it by replaying its batches."""

    replayable: bool

    def ask(self) -> np.ndarray:
        """The next batch X (n, 6) inside the bounds; empty once the optimizer has stopped by itself."""

    def tell(self, scored) -> None:
        """The batch's score columns by name (J, violation, objective, metrics): a dict of arrays or a DataFrame."""


def library_seed(generator: np.random.Generator) -> int:
    """An integer seed for a library that takes one, drawn from our generator."""
    return int(generator.integers(2**31 - 1))
