"""Scrambled Sobol points over the bounds (scipy.stats.qmc), batch after batch."""

import warnings

import numpy as np


class SobolSearch:
    """Random search with a low-discrepancy sequence; the baseline is the first point when asked for."""

    replayable = True

    def __init__(self, problem, settings, generator):
        from scipy.stats import qmc

        self.sampler = qmc.Sobol(len(problem.names), scramble=True, seed=generator)
        self.lower, self.upper = problem.bounds.T
        self.batch = settings.options.batch_size
        self.start = problem.baseline.copy() if settings.options.include_baseline else None

    def ask(self) -> np.ndarray:
        """The next batch of points."""
        # batches that are not powers of two keep a scrambled net's spread, not its balance
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", UserWarning)
            unit = self.sampler.random(self.batch)
        X = self.lower + unit * (self.upper - self.lower)
        if self.start is not None:
            X[0], self.start = np.clip(self.start, self.lower, self.upper), None
        return X

    def tell(self, scored) -> None:
        """Nothing to learn."""
