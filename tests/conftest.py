"""Shared fixtures: composed configs and problems, Hydra state cleared after each use."""

import os

import pytest

import fpid


@pytest.fixture(scope="session", autouse=True)
def figure_cache(tmp_path_factory):
    """The fuzzy layer's figures cached in a folder of this session (runs started by tests inherit it), not ~/.cache."""
    previous = os.environ.get("XDG_CACHE_HOME")
    os.environ["XDG_CACHE_HOME"] = str(tmp_path_factory.mktemp("cache"))
    yield
    if previous is None:
        os.environ.pop("XDG_CACHE_HOME")
    else:
        os.environ["XDG_CACHE_HOME"] = previous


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
