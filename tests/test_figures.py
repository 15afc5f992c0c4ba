"""The fuzzy layer's figures: drawn once per version of the code that draws them, then read back."""

import os
import signal

import matplotlib
import numpy as np
import pandas as pd
import pytest

from fpid.store import figures
from fpid.store.drawing import FigureWorker
from fpid.store.files import RunFileError, RunWriteError


def test_fuzzy_layer_figures_are_drawn_once_and_read_back(tmp_path, monkeypatch):
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path))
    first = figures.fuzzy_layer_png()
    folder = figures.figure_cache()
    assert folder.is_relative_to(tmp_path) and sorted(path.name for path in folder.iterdir()) == sorted(first)
    monkeypatch.setattr(figures, "FUZZY_FIGURES", {name: lambda: pytest.fail("drawn again") for name in first})
    assert figures.fuzzy_layer_png() == first


def test_another_matplotlib_draws_them_again(tmp_path, monkeypatch):
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path))
    before = figures.figure_cache()
    monkeypatch.setattr(matplotlib, "__version__", matplotlib.__version__ + ".other")
    assert figures.figure_cache() != before


def test_an_unwritable_cache_only_costs_the_drawing(tmp_path, monkeypatch):
    blocked = tmp_path / "not-a-folder"
    blocked.write_text("")
    monkeypatch.setenv("XDG_CACHE_HOME", str(blocked))
    rendered = figures.fuzzy_layer_png()
    assert set(rendered) == {"membership.png", "surfaces.png"}
    assert all(data.startswith(b"\x89PNG") for data in rendered.values())


def test_a_cache_that_refuses_writes_only_costs_the_drawing(tmp_path, monkeypatch):
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path))

    def refuse(data, path):
        raise RunWriteError(f"{path}: cannot write (Read-only file system)")

    monkeypatch.setattr(figures, "write_png", refuse)
    assert set(figures.fuzzy_layer_png()) == {"membership.png", "surfaces.png"}


def test_no_home_directory_means_no_cache(monkeypatch):
    monkeypatch.delenv("XDG_CACHE_HOME", raising=False)

    def homeless():
        raise RuntimeError("Could not determine home directory.")

    monkeypatch.setattr(figures.Path, "home", homeless)
    assert figures.figure_cache() is None
    assert set(figures.fuzzy_layer_png()) == {"membership.png", "surfaces.png"}


def test_a_figure_child_killed_by_a_signal_is_one_error_without_a_traceback(tmp_path, capfd):
    """SIGTERM to the process group while the figures are drawn: the sending thread must not print a traceback."""
    worker = FigureWorker(tmp_path)
    os.kill(worker.process.pid, signal.SIGTERM)
    worker.process.join(timeout=30)
    trace = pd.DataFrame(np.zeros((200_000, 9)), columns=list("trzeuckid"))  # more than a pipe holds
    worker.draw({"pso_fuzzy_pid": trace}, pd.DataFrame({"J": [1.0]}), 200.0, None)
    with pytest.raises(RunFileError, match="the child drawing them was stopped by SIGTERM"):
        worker.finish()
    assert "Traceback" not in capfd.readouterr().err
