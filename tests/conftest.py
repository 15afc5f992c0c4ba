"""Shared fixtures: composed configs and problems, Hydra state cleared after each use."""

import pytest

import fpid


@pytest.fixture(scope="session")
def paper_cfg():
    """The paper experiment's composed config."""
    return fpid.compose("paper")


@pytest.fixture(scope="session")
def problem(paper_cfg):
    """The paper problem (1 m step, 10 s, dt = 1 ms)."""
    return fpid.Problem(paper_cfg)


@pytest.fixture(scope="session")
def short_problem():
    """A 2 s horizon problem for slow reference comparisons."""
    return fpid.Problem(fpid.compose("paper", ["sim.duration=2.0"]))
