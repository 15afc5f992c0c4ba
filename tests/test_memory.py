"""The memory guard's estimate against the measured peak of a run's processes, at two durations."""

import subprocess
import sys
import time
from pathlib import Path

import pytest

import fpid
from fpid.settings.memory import check_disk, memory_estimate
from fpid.settings.settings import Settings
from tests.processes import descendants

ROOT = Path(__file__).resolve().parent.parent


def peaks(pid: int) -> dict[int, int]:
    """Each process of the tree below (and at) pid: its peak resident memory so far (VmHWM, bytes)."""
    tree = {pid} | descendants(pid)
    found = {}
    for member in tree:
        try:
            lines = Path(f"/proc/{member}/status").read_text().splitlines()
        except OSError:
            continue
        for line in lines:
            if line.startswith("VmHWM"):
                found[member] = int(line.split()[1]) * 1024
    return found


@pytest.mark.e2e
@pytest.mark.parametrize("duration", [30, 120])
def test_the_estimate_bounds_the_measured_peak_of_every_process_and_is_within_twice_it(tmp_path, duration):
    overrides = ["+experiment=paper", f"sim.duration={duration}", "optimizer.budget=60", "progress=false"]
    process = subprocess.Popen([sys.executable, "-m", "fpid.run", *overrides, f"hydra.run.dir={tmp_path / 'run'}"],
                               cwd=ROOT, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    measured = {}
    while process.poll() is None:
        for member, peak in peaks(process.pid).items():
            measured[member] = max(measured.get(member, 0), peak)
        time.sleep(0.02)
    assert process.returncode == 0, process.stderr.read()[-2000:]
    settings = Settings.parse(fpid.compose(overrides[0][12:], overrides[1:]))
    estimate = memory_estimate(settings.sim.samples, 1, settings.workers, 60, True, True)
    total = sum(measured.values())
    assert total <= estimate <= 2 * total, f"measured {total / 1e6:.0f} MB, estimated {estimate / 1e6:.0f} MB"


def test_the_memory_limit_is_named_as_typed():
    with pytest.raises(ValueError, match=r"^sim.duration / sim.dt: .* above memory_limit_gb = 0.2 GB"):
        Settings.parse(fpid.compose("paper", ["sim.duration=100", "memory_limit_gb=0.2"]))
    with pytest.raises(ValueError, match=r"^memory_limit_gb: expected a number > 0"):
        Settings.parse(fpid.compose("paper", ["memory_limit_gb=-1"]))
    with pytest.raises(ValueError, match=r"^optimizer.budget: 1,000,000,000 evaluations' history need about"):
        Settings.parse(fpid.compose("paper", ["optimizer.budget=1000000000"]))


def test_traces_that_would_not_fit_on_the_disk_are_refused_in_one_line():
    check_disk(10001, 3, 1e9, "runs/x")
    with pytest.raises(ValueError, match=r"^traces: traces.mcap needs about 0.24 GB \(1,000,001 samples x 3 "
                                         r"controllers\), the disk holding runs/x has 0.1 GB free; traces=false"):
        check_disk(1_000_001, 3, 1e8, "runs/x")
