"""The SIMD kernel against the readable reference `fpid.model.kernel.closed_loop`: every metric bit for bit."""

import os
import subprocess
import sys

import numpy as np
import pytest

import fpid
from fpid.model.fuzzy import build_slot_table, pack_corners, set_constants
from fpid.model.kernel import closed_loop
from fpid.model.simd import BLOCKS, SIXTH, blocks, fast_metrics
from fpid.names import RAW_METRICS, SR, SR_SOFT, TRACE_FIELDS


def reference_and_fast(problem, X) -> tuple[np.ndarray, np.ndarray]:
    """Metrics of X from the reference kernel and from the SIMD one."""
    assert problem.fast
    fast = problem.raw_metrics(X)
    problem.fast = False
    try:
        reference = problem.raw_metrics(X)
    finally:
        problem.fast = True
    return reference, fast


def random_particles(problem, count: int, seed: int = 0) -> np.ndarray:
    """Uniform particles inside the search bounds."""
    return np.random.default_rng(seed).uniform(*problem.bounds.T, (count, 6))


def test_random_paper_particles_are_bit_identical(problem):
    reference, fast = reference_and_fast(problem, random_particles(problem, 1024))
    np.testing.assert_array_equal(fast, reference)
    soft, counted = reference[:, 0, SR_SOFT], reference[:, 0, SR]
    assert fast.shape[2] == len(RAW_METRICS) == 9 and np.all(soft <= counted)  # the soft share is compared too
    assert np.sum((soft > 0) & (soft < counted)) > 100  # partly saturated samples in most particles


def test_diverging_particles_are_bit_identical():
    problem = fpid.Problem(fpid.compose("paper", ["controller.u_max=1e12"]))  # no saturation to hold them back
    rng = np.random.default_rng(1)
    X = random_particles(problem, 61, 2)
    X[:, :3] *= rng.choice([-1.0, 30.0], (61, 3))  # negative or huge gains: loops that blow up at different steps
    reference, fast = reference_and_fast(problem, X)
    assert reference[:, 0, 5].sum() > 10 and (reference[:, 0, 5] == 0).sum() > 0
    np.testing.assert_array_equal(fast, reference)


@pytest.mark.parametrize("overrides", [["fitness.saturation_fraction=1.0"], ["fitness.saturation_fraction=1.2"],
                                       ["fitness.saturation_fraction=0.5", "sim.step=5"]])
def test_the_soft_share_without_a_band_is_the_count_in_both_kernels(overrides):
    """At a level of u_max or above there is no band: Sr_soft is Sr's count; with a wide band, bit-identical too."""
    problem = fpid.Problem(fpid.compose("paper", overrides))
    X = np.vstack([problem.baseline, random_particles(problem, BLOCKS[0] + 9, 6)])
    reference, fast = reference_and_fast(problem, X)
    np.testing.assert_array_equal(fast, reference)
    if problem.settings.fitness.saturation_fraction >= 1.0:
        np.testing.assert_array_equal(reference[..., SR_SOFT], reference[..., SR])
    else:
        assert np.all(reference[..., SR_SOFT] <= reference[..., SR]) and np.any(reference[..., SR_SOFT] > 0)


@pytest.mark.parametrize("overrides", [
    ["sim.disturbance.amplitude=20", "sim.disturbance.noise_std=0.002"],
    ["controller.derivative_kick=false"],
    ["sim.step=-2.0"],
    ["sim.step=5"],  # a saturated limit cycle
    ["controller.anti_windup=back_calculation", "sim.step=5", "controller.tracking_time=0.3"],
    ["controller.command_rate=2.0", "controller.prefilter=0.2", "sim.step=10"],
    ["sim.staircase=[[0,1],[3,2],[6,-1]]", "sim.step_time=0"],
    ["+experiment=robust"],  # 25 conditions in one call
    ["sim.duration=2", "sim.dt=0.004"],
])
def test_every_kernel_option_is_bit_identical(overrides):
    experiment = "robust" if "+experiment=robust" in overrides else "paper"
    problem = fpid.Problem(fpid.compose(experiment, [o for o in overrides if not o.startswith("+")]))
    X = np.vstack([problem.baseline, random_particles(problem, 2 * BLOCKS[0] + 3, 4)])  # every block width
    reference, fast = reference_and_fast(problem, X)
    np.testing.assert_array_equal(fast, reference)


def test_blocks_cover_every_particle_once_with_little_padding():
    assert blocks(0) == []
    for count in range(1, 200):
        runs = blocks(count)
        assert [start for start, _, _ in runs] == [0] + [stop for _, stop, _ in runs[:-1]]
        assert runs[-1][1] == count and all(block in BLOCKS for _, _, block in runs)
        padding = sum(-(-(stop - start) // block) * block - (stop - start) for start, stop, block in runs)
        assert padding < BLOCKS[-1]
    assert blocks(15) == [(0, 15, 16)] and blocks(1024) == [(0, 1024, 32)] and blocks(20) == [(0, 16, 16), (16, 20, 8)]


@pytest.mark.parametrize("count", [1, 7, 9, 15, 17, 31, 33, 57])
def test_partial_blocks_give_the_same_rows(problem, count):
    X = random_particles(problem, count, 5)
    reference, fast = reference_and_fast(problem, X)
    np.testing.assert_array_equal(fast, reference)


def test_another_plant_order_falls_back_to_the_reference():
    problem = fpid.Problem(fpid.compose("paper", ["plant.den=[1.0,10.0997,8.3879,0.0]", "plant.num=[5.226,35.2459]",
                                                 "~plant.deviation.den_s3"]))
    assert not problem.fast and problem.raw_metrics(problem.baseline).shape == (1, 1, len(RAW_METRICS))


def test_built_in_set_constants_are_the_fuzzy_layers():
    """The constants and simplifications fast_closed_loop builds in, against `fpid.model.fuzzy.set_constants`."""
    constants = set_constants()
    ends = {0: (1.0, 0.5, -2.5, 1.0, SIXTH), 6: (1.0, 0.5, 2.5, -1.0, -SIXTH)}
    for k in range(7):
        peak = k - 3.0
        c1, c2, m1, m2, m3 = ends.get(k, (2.0, 1.0, 2.0 * peak, -peak, 0.0))
        np.testing.assert_array_equal(constants[k], [c1, c2, m1, m2, m3, peak - 0.5])
    assert np.signbit(constants[3, 3]) and constants[3, 2] == 0.0  # set 3: m2 = -0.0, m1 = 0, moment term 0.5 h(1-h)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_any_rule_table_is_bit_identical(problem, seed):
    """Random tables fire every set at every corner, next to sets of every kind, in both kernels."""
    rules = np.random.default_rng(seed).integers(0, 7, (3, 7, 7))
    X = random_particles(problem, 3 * BLOCKS[0] - 5, seed)
    c = problem.stacked
    plants, signals = (c.A, c.B, c.C), (c.commands, c.references, c.disturbances, problem.noise)
    fast, reference = np.zeros((X.shape[0], 1, len(RAW_METRICS))), np.zeros((X.shape[0], 1, len(RAW_METRICS)))
    fast_metrics(X, *plants, pack_corners(rules), *problem.kernel_settings, *signals, metrics=fast)
    closed_loop(X, *plants, build_slot_table(rules), *problem.kernel_settings, *signals, reference,
                np.zeros((0, 0, len(TRACE_FIELDS))))
    np.testing.assert_array_equal(fast, reference)


AVX2 = "+64bit,+avx,+avx2,+bmi,+bmi2,+cmov,+cx16,+f16c,+fma,+fxsr,+lzcnt,+mmx,+movbe,+popcnt,+sse,+sse2,+sse3," \
       "+sse4.1,+sse4.2,+ssse3,+xsave"
AVX2_CHECK = """
import numpy as np, fpid
from fpid.app.bench import vector_path
problem = fpid.Problem(fpid.compose("paper", ["controller.u_max=1e12"]))
X = np.random.default_rng(3).uniform(*problem.bounds.T, (15, 6))  # one block of 16: one compilation
X[::3, :3] *= 30.0  # some loops diverge
fast = problem.raw_metrics(X)
problem.fast = False
print(vector_path(), "identical" if np.array_equal(fast, problem.raw_metrics(X)) else "different")
"""


@pytest.mark.e2e
def test_a_cpu_without_avx512_gets_bit_identical_metrics(tmp_path):
    """The kernel compiled for AVX2 only (NUMBA_CPU_NAME / NUMBA_CPU_FEATURES), in a fresh process and cache."""
    env = {**os.environ, "NUMBA_CPU_NAME": "haswell", "NUMBA_CPU_FEATURES": AVX2, "NUMBA_CACHE_DIR": str(tmp_path)}
    result = subprocess.run([sys.executable, "-c", AVX2_CHECK], env=env, capture_output=True, text=True, check=True)
    assert result.stdout.startswith("AVX2 (4 doubles a register, no AVX-512) for haswell")
    assert result.stdout.rstrip().endswith("identical")
