"""The exported C controller: bit for bit the kernel in closed loop (double), close in float; harness and tools."""

import ctypes
import json
import re
import shutil
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from omegaconf import OmegaConf

import fpid
from fpid.export import export_run
from fpid.export.__main__ import main as export_main
from fpid.export.literals import hexadecimal, parse_hexadecimal, rounded
from fpid.export.rules import compact_rules, rebuild
from fpid.export.verify import Controller, closed_loop, compile_unity, compiler, loop_metrics
from fpid.export.writer import c_files
from fpid.names import DIVERGED
from fpid.store.traces import write_traces

ROOT = Path(__file__).resolve().parents[1]
CC = compiler()
pytestmark = [pytest.mark.e2e, pytest.mark.skipif(CC is None, reason="no C compiler (cc, or $CC) on PATH")]

# The tuned rows of params.parquet of `+experiment=paper` and `+experiment=robust` at seed 0 (commit 88958ae);
# any parameter vector would do: the claim is that the export of a vector equals the kernel on that vector.
PAPER_TUNED = [600.0, 0.0001983067466439308, 59.089873402749056, 2.2281439145794266, 0.16578676180401125, 3.0]
ROBUST_TUNED = [102.37048609386639, 0.0, 61.63343526457947, 0.23225618242704182, 3.5506265860303055, 3.0]
TRACE_COLUMNS = ("u", "z", "ec", "kp", "ki", "kd")
STRICT = ["-std=c99", "-Wall", "-Wextra", "-Wpedantic", "-Werror", "-O2", "-ffp-contract=off"]


def bits(values) -> np.ndarray:
    """float64 values as their int64 bit patterns (so -0.0 != 0.0 and every last bit counts)."""
    return np.ascontiguousarray(values, dtype=np.float64).view(np.int64)


def controllers(problem, thetas: dict, directory: Path, precision: str = "double") -> dict:
    """{name: Controller} of every theta, all compiled into one library (one translation unit)."""
    directory.mkdir(parents=True, exist_ok=True)
    for name, theta in thetas.items():
        for file, text in c_files(problem, theta, name, precision).items():
            (directory / file).write_text(text)
    libraries = [ctypes.CDLL(str(path)) for path in compile_unity(directory, directory / "libcontrollers.so")]
    return {name: Controller(next(lib for lib in libraries if hasattr(lib, f"{name}_step")), name, precision)
            for name in thetas}


def assert_bit_identical(problem, theta, controller) -> int:
    """The C loop's u, z, ec and gains equal the kernel's trace bit for bit; the number of samples compared back."""
    trace = problem.simulate(theta)
    loop = closed_loop(controller, problem)
    samples = loop["samples"]
    diverged = bool(problem.raw_metrics(theta)[0, 0, DIVERGED])
    assert diverged == (samples < len(trace)), (theta, samples)
    for column in TRACE_COLUMNS:
        kernel = trace[column].to_numpy()
        assert np.array_equal(bits(loop[column]), bits(kernel[:samples])), (column, theta)
        assert not np.any(kernel[samples:]), column  # the kernel's trace stops where the C latched its fault
    return samples


@pytest.fixture(scope="module")
def paper():
    """The paper problem (10 s, dt = 1 ms, derivative kick on, conditional integration)."""
    return fpid.Problem(fpid.compose("paper"))


@pytest.fixture(scope="module")
def paper_controllers(paper, tmp_path_factory):
    """The paper run's tuned controller and the baseline, in double and in single precision."""
    thetas = {"tuned": PAPER_TUNED, "baseline": paper.baseline}
    root = tmp_path_factory.mktemp("paper")
    return {precision: controllers(paper, thetas, root / precision, precision) for precision in ("double", "single")}


@pytest.mark.parametrize("name", ["tuned", "baseline"])
def test_double_is_the_kernel_bit_for_bit_in_closed_loop(paper, paper_controllers, name):
    theta = PAPER_TUNED if name == "tuned" else paper.baseline
    controller = paper_controllers["double"][name]
    assert assert_bit_identical(paper, theta, controller) == paper.settings.sim.samples
    metrics = loop_metrics(closed_loop(controller, paper), paper)
    kernel = paper.raw_metrics(theta)[0, 0]
    assert [metrics[key] for key in ("ITAE", "Ts", "OS", "Eu")] == kernel[:4].tolist()  # exactly the kernel's


def test_robust_run_rate_limit_and_back_calculation(tmp_path):
    cfg = fpid.compose("robust")
    problem = fpid.Problem(cfg)
    c = problem.settings.controller
    assert c.command_rate == 2.0 and c.anti_windup == "back_calculation" and c.derivative_kick
    made = controllers(problem, {"robust_tuned": ROBUST_TUNED, "robust_baseline": problem.baseline}, tmp_path)
    assert assert_bit_identical(problem, ROBUST_TUNED, made["robust_tuned"]) == problem.settings.sim.samples
    assert assert_bit_identical(problem, problem.baseline, made["robust_baseline"]) == problem.settings.sim.samples


def test_every_path_the_kick_rule_prefilter_and_disturbance(tmp_path):
    """No derivative kick (the jump kept out of e_k-1), rate limit then prefilter, a wave disturbance, a staircase."""
    overrides = ["sim.duration=4", "sim.step_time=0", "controller.derivative_kick=false", "controller.prefilter=0.3",
                 "controller.command_rate=1.5", "sim.disturbance.amplitude=20", "sim.staircase=[[0.5,1.0],[1.5,2.5]]"]
    problem = fpid.Problem(fpid.compose("paper", overrides))
    rng = np.random.default_rng(1)
    thetas = {"path_baseline": problem.baseline, "path_tuned": PAPER_TUNED}
    thetas.update({f"path_{i}": rng.uniform(problem.bounds[:, 0], problem.bounds[:, 1]) for i in range(4)})
    made = controllers(problem, thetas, tmp_path)
    for name, theta in thetas.items():
        assert assert_bit_identical(problem, theta, made[name]) > 0
    back = fpid.Problem(fpid.compose("paper", overrides + ["controller.anti_windup=back_calculation"]))
    made = controllers(back, {"back_tuned": PAPER_TUNED}, tmp_path / "back")
    assert assert_bit_identical(back, PAPER_TUNED, made["back_tuned"]) == back.settings.sim.samples


def test_one_hundred_random_vectors_within_the_bounds(tmp_path):
    problem = fpid.Problem(fpid.compose("paper", ["sim.duration=2"]))
    rng = np.random.default_rng(23)
    thetas = {f"random_{i:03d}": rng.uniform(problem.bounds[:, 0], problem.bounds[:, 1]) for i in range(100)}
    made = controllers(problem, thetas, tmp_path)
    samples = [assert_bit_identical(problem, theta, made[name]) for name, theta in thetas.items()]
    assert sum(s == problem.settings.sim.samples for s in samples) >= 50  # most run the whole horizon


def test_with_sensor_noise_the_double_differs_by_rounding_only(paper_controllers, record_property):
    """The kernel's e = (r - z) - n against the C's r - (z + n): the same up to a rounding, and so u."""
    noisy = fpid.Problem(fpid.compose("paper", ["sim.disturbance.noise_std=0.01"]))
    trace = noisy.simulate(PAPER_TUNED)
    loop = closed_loop(paper_controllers["double"]["tuned"], noisy, noisy=True)
    difference = np.abs(loop["u"] - trace.u.to_numpy())
    record_property("noise_max_du", float(difference.max()))
    assert loop["samples"] == len(trace) and difference.max() < 1e-9 and difference[0] == 0.0


def test_single_precision_metrics_within_half_a_percent(paper, paper_controllers, record_property):
    double = loop_metrics(closed_loop(paper_controllers["double"]["tuned"], paper), paper)
    single = loop_metrics(closed_loop(paper_controllers["single"]["tuned"], paper), paper)
    relative = {key: (single[key] - double[key]) / double[key] for key in double}
    record_property("single_vs_double", json.dumps(relative))
    print("single vs double, relative:", relative)
    assert all(abs(value) < 0.005 for value in relative.values()), relative


def test_a_fault_latches_until_reset(paper, paper_controllers):
    controller = paper_controllers["double"]["tuned"]
    trace = paper.simulate(PAPER_TUNED)
    first = (float(trace.r[1000]), float(trace.z[1000]))
    for reference, measurement in ((0.0, float("nan")), (float("inf"), 0.0), (0.0, 2e6), (-2e6, 0.0)):
        controller.reset()
        assert controller.step(reference, measurement) == 0.0 and controller.state.fault == 1
        assert controller.step(*first) == 0.0  # latched: rudder neutral until reset
        controller.reset()
        assert controller.state.fault == 0 and controller.step(0.0, 0.0) == trace.u[0]


@pytest.fixture(scope="module")
def run_folder(paper, tmp_path_factory):
    """A finished paper run folder as python -m fpid.run writes one, with the tuned row pinned above."""
    directory = tmp_path_factory.mktemp("run")
    (directory / ".hydra").mkdir()
    OmegaConf.save(fpid.compose("paper"), directory / ".hydra" / "config.yaml")
    rows = {"pid": [*paper.baseline[:5], 0.0], "fuzzy_pid": paper.baseline.tolist(), "pso_fuzzy_pid": PAPER_TUNED}
    params = pd.DataFrame(list(rows.values()), columns=list(paper.names))
    params.insert(0, "controller", list(rows))
    params.to_parquet(directory / "params.parquet", index=False)
    (directory / "run.json").write_text(json.dumps({"status": "complete", "git_commit": "88958ae", "overrides": []}))
    write_traces({"pso_fuzzy_pid": paper.simulate(PAPER_TUNED)}, directory / "traces.mcap")
    return directory


def make(directory: Path, target: str = "check") -> subprocess.CompletedProcess:
    """make -C directory target, captured."""
    return subprocess.run(["make", "-C", str(directory), target], capture_output=True, text=True)


@pytest.fixture(scope="module")
def exported(run_folder, tmp_path_factory):
    """python -m fpid.export RUN --out OUT, in double (timed with make check) and in single."""
    out = tmp_path_factory.mktemp("export")
    started = time.perf_counter()
    command = [sys.executable, "-m", "fpid.export", str(run_folder), "--out", str(out / "double"), "--prefix", "depth"]
    result = subprocess.run(command, capture_output=True, text=True, cwd=ROOT)
    assert result.returncode == 0, result.stderr
    check = make(out / "double")
    print(f"export + make check: {time.perf_counter() - started:.2f} s")
    assert check.returncode == 0, check.stdout + check.stderr
    export_run(run_folder, out=out / "single", precision="single", prefix="depth")
    return {"double": out / "double", "single": out / "single", "check": check.stdout}


def test_the_harness_passes_and_one_changed_constant_fails(exported, tmp_path):
    assert "10001 samples" in exported["check"] and "bit for bit" in exported["check"]
    header = (exported["double"] / "depth.c").read_text()
    readme = (exported["double"] / "README.md").read_text()
    assert "DEPTH_SAMPLE_TIME` = 0.001 s (1000 Hz)" in readme and "222.5 rudder units" in readme
    assert "run folder:" in header and "git commit: 88958ae" in header and "seed: 0" in header
    assert "reproduces the run's recorded u (traces.mcap) bit for bit" in header
    single = make(exported["single"])
    assert single.returncode == 0 and "within the tolerance" in single.stdout, single.stdout + single.stderr
    changed = tmp_path / "changed"
    shutil.copytree(exported["double"], changed)
    source = changed / "depth.c"
    line = re.search(r"static const real DERIVATIVE_SCALE = (\S+);", source.read_text())
    value = parse_hexadecimal(line.group(1))
    source.write_text(source.read_text().replace(line.group(0), line.group(0).replace(
        line.group(1), hexadecimal(np.nextafter(value, np.inf), "double"))))  # one unit in the last place
    result = make(changed)
    assert result.returncode != 0 and "MISMATCH at sample k = " in result.stderr, result.stdout + result.stderr


def test_the_vectors_read_back_exactly(exported, paper):
    from fpid.export.harness import read_vectors

    vectors = read_vectors(exported["double"] / "test_vectors.csv")
    trace = paper.simulate(PAPER_TUNED)
    for column, field in (("reference", "r"), ("measurement", "z"), ("u", "u"), ("t", "t")):
        assert np.array_equal(bits(vectors[column]), bits(trace[field])), column


@pytest.mark.parametrize("precision", ["double", "single"])
def test_strict_flags_and_nothing_to_link(exported, precision):
    directory = exported[precision]
    extra = ["-Wdouble-promotion", "-Wconversion", "-Wshadow", "-Wcast-qual", "-Wstrict-prototypes"]
    obj = directory / "strict.o"
    result = subprocess.run([CC, *STRICT, *extra, "-c", "-o", str(obj), str(directory / "depth.c")],
                            capture_output=True, text=True)
    assert result.returncode == 0, result.stderr
    nm = shutil.which("nm")
    if nm:  # no libm, no malloc, no stdio: the object needs no symbol from anywhere
        undefined = subprocess.run([nm, "-u", str(obj)], capture_output=True, text=True).stdout.split()
        assert undefined == [], undefined
    text = (directory / "depth.c").read_text()
    assert not re.search(r"\b(malloc|calloc|realloc|free)\s*\(|\bwhile\s*\(|\bgoto\b|^static (?!const)\w+ \w+\s*[=;[]",
                         text, re.M)


@pytest.mark.skipif(" fma " not in Path("/proc/cpuinfo").read_text() if Path("/proc/cpuinfo").exists() else True,
                    reason="no FMA on this CPU: contraction cannot change anything here")
def test_fused_multiply_add_breaks_the_bits_and_the_flag_prevents_it(exported, tmp_path):
    """Why -ffp-contract=off: with FMA instructions allowed (-march=native) and contraction on, u changes."""
    directory = exported["double"]
    for contract, same in (("fast", False), ("off", True)):
        binary = tmp_path / f"harness_{contract}"
        subprocess.run([CC, "-std=c99", "-O2", "-march=native", f"-ffp-contract={contract}", "-o", str(binary),
                        str(directory / "main.c"), str(directory / "depth.c")], check=True)
        result = subprocess.run([str(binary), str(directory / "test_vectors.csv")], capture_output=True, text=True)
        assert (result.returncode == 0) == same, result.stdout + result.stderr


def test_sanitizers_report_nothing(exported):
    result = make(exported["double"], "sanitize")
    assert result.returncode == 0, result.stdout + result.stderr
    assert "runtime error" not in result.stderr and "AddressSanitizer" not in result.stderr


@pytest.mark.skipif(shutil.which("valgrind") is None, reason="valgrind not installed")
def test_valgrind_memcheck_reports_nothing(exported):
    result = make(exported["double"], "valgrind")
    assert result.returncode == 0, result.stdout + result.stderr


def test_literals_round_trip_exactly():
    rng = np.random.default_rng(5)
    values = np.concatenate([rng.standard_normal(200) * 10.0 ** rng.integers(-300, 300, 200),
                             [0.0, -0.0, 1 / 3, 5e-324, 1e300, -2.5]])
    for value in values:
        assert bits([parse_hexadecimal(hexadecimal(value, "double"))]) == bits([value])
    for value in values[np.abs(values) < 1e30]:
        if value == 0.0 or abs(value) > 1e-30:
            assert parse_hexadecimal(hexadecimal(value, "single")) == rounded(value, "single") == np.float32(value)


def test_the_compact_rules_rebuild_the_kernel_table():
    from fpid.model.fuzzy import SLOT_TABLE

    assert np.array_equal(bits(rebuild(compact_rules())), bits(SLOT_TABLE))


def test_bad_input_is_one_line(run_folder, tmp_path, capsys):
    for arguments, words in (([str(run_folder), "--controller", "nope"], "has no row 'nope'"),
                             ([str(run_folder), "--prefix", "2x"], "--prefix: expected a C identifier"),
                             ([str(tmp_path)], "config.yaml: missing")):
        assert export_main([*arguments, "--out", str(tmp_path / "x")]) == 2
        error = capsys.readouterr().err
        assert error.startswith("fpid.export: error: ") and words in error, error
