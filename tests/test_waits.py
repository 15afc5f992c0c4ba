"""No silent waits: numba's first compilation is announced, matplotlib's font cache does not talk over the bar."""

import os
import subprocess
import sys
from pathlib import Path

import numba
import pytest

from fpid.app.job import reporter
from fpid.model.compiling import compile_notice

ROOT = Path(__file__).resolve().parents[1]


def test_a_compilation_is_announced_once_and_a_cached_kernel_is_not():
    @numba.njit
    def add_one(x):
        return x + 1

    said = []
    with compile_notice(said.append):
        add_one(1)
        add_one(2)
    assert said[0] == "compiling the kernel (first run only)…" and said[1].startswith("compiled in") and len(said) == 2
    with compile_notice(said.append):
        add_one(3)  # compiled already: nothing to say
    assert len(said) == 2


@pytest.mark.e2e
def test_a_cold_font_cache_leaves_the_console_and_run_log_alone(tmp_path):
    directory = tmp_path / "run"
    command = [sys.executable, "-m", "fpid.run", "+experiment=paper", "optimizer.budget=24", "optimizer.swarm_size=6",
               "sim.duration=2", "traces=false", f"hydra.run.dir={directory}"]
    result = subprocess.run(command, cwd=ROOT, capture_output=True, text=True, timeout=300,
                            env={**os.environ, "MPLCONFIGDIR": str(tmp_path / "matplotlib")})
    assert result.returncode == 0, result.stderr[-2000:]
    assert list((tmp_path / "matplotlib").glob("fontlist-*.json"))  # the cache was built by this run
    for text in (result.stdout, result.stderr, (directory / "run.log").read_text()):
        assert "fontManager" not in text and "font cache" not in text


def test_the_bar_clock_starts_at_the_first_batch_so_set_up_time_is_not_in_its_rate():
    import io
    from types import SimpleNamespace

    from tqdm import tqdm

    shown = io.StringIO()
    bar = tqdm(total=7650, initial=0, file=shown)
    bar.start_t -= 60.0  # as if the optimizer's set-up had taken a minute
    report, best = reporter(bar), SimpleNamespace(J=1.5, feasible=True)
    report(30, best)
    assert bar.initial == 30 and bar.format_dict["elapsed"] < 5.0  # the minute is not the tuning's
    started = bar.start_t
    report(60, best)
    assert bar.start_t == started and bar.initial == 30 and bar.n == 60  # later batches only count
    bar.close()
    last = shown.getvalue().split("\r")[-1]
    assert "60/7650" in last and last.endswith("\n")  # close() writes the final frame and its newline
