"""Batched kernel against a slow, obvious per-step reference with a dense-grid Mamdani centroid."""

import numpy as np
import pytest

from fpid.model import metrics
from fpid.model.fuzzy import RULES, membership

UNIVERSE = np.linspace(-3, 3, 6001)
SETS = membership(UNIVERSE).T  # (7, grid)


def grid_mamdani(e: float, ec: float) -> np.ndarray:
    """min AND/implication, max aggregation, centroid by the trapezoid rule on a 6001-point grid."""
    strength = np.minimum(membership(e)[:, None], membership(ec)[None, :])
    out = []
    for o in range(3):
        per_set = np.zeros(7)
        np.maximum.at(per_set, RULES[o].ravel(), strength.ravel())
        aggregate = np.max(np.minimum(per_set[:, None], SETS), axis=0)
        out.append(np.trapezoid(UNIVERSE * aggregate, UNIVERSE) / np.trapezoid(aggregate, UNIVERSE))
    return np.array(out)


def reference_loop(problem, theta):
    """The documented control law, one Python step at a time."""
    s = problem.settings
    c = s.controller
    kp0, ki0, kd0, ke, kec, ku = theta
    dt, tf, u_max = s.sim.dt, c.derivative_filter, c.u_max
    x = np.zeros(problem.plant.A.shape[0])
    integral, rate = 0.0, 0.0
    previous, command = -problem.noise[0], 0.0  # at rest before t = 0
    reference, disturbance = problem.stacked.references[0], problem.stacked.disturbances[0]
    rows = []
    for k in range(s.sim.samples):
        z = problem.plant.C @ x
        true_error = reference[k] - z
        error = true_error - problem.noise[k]
        if not c.derivative_kick:  # a command step bypasses de/dt
            previous += reference[k] - command
        command = reference[k]
        rate = (tf * rate + error - previous) / (tf + dt)
        previous = error
        dkp, dki, dkd = grid_mamdani(ke * error, kec * rate)
        kp = kp0 + dkp * ku * c.output_scales[0]
        ki = ki0 + dki * ku * c.output_scales[1]
        kd = kd0 + dkd * ku * c.output_scales[2]
        raw = kp * error + ki * integral + kd * rate
        u = float(np.clip(raw, -u_max, u_max))
        if not (abs(raw) >= u_max and error * raw > 0):
            integral += error * dt
        rows.append((k * dt, reference[k], z, true_error, rate, u, kp, ki, kd))
        x = problem.plant.A @ x + problem.plant.B * (u + disturbance[k])
    return np.array(rows)


@pytest.mark.parametrize("theta", [[300, 0.5, 35, 3, 0.45, 1.0], [420, 1.5, 50, 1.2, 0.8, 2.0]])
def test_kernel_trace_matches_the_slow_reference(short_problem, theta):
    trace = short_problem.simulate(theta).to_numpy()
    reference = reference_loop(short_problem, np.array(theta, dtype=float))
    np.testing.assert_allclose(trace[:, 2], reference[:, 2], atol=1e-4)  # depth, m
    np.testing.assert_allclose(trace[:, 5], reference[:, 5], atol=0.05, rtol=1e-3)  # rudder command
    np.testing.assert_allclose(trace[:, 6:], reference[:, 6:], atol=1e-3 * 10, rtol=1e-4)  # gains


def test_kernel_metrics_equal_the_reference_definitions_on_its_trace(short_problem):
    theta = np.array([350, 0.8, 40, 2.0, 0.5, 1.5])
    trace = short_problem.simulate(theta)
    row = short_problem.evaluate(theta).iloc[0]
    t, e, z, u = trace.t.to_numpy(), trace.e.to_numpy(), trace.z.to_numpy(), trace.u.to_numpy()
    c = short_problem.settings
    assert row.ITAE == pytest.approx(metrics.itae(t, e), rel=1e-9)
    assert row.Ts == pytest.approx(metrics.settling_time(t, e, 1.0, c.fitness.settling_band), rel=1e-9)
    assert row.OS == pytest.approx(metrics.overshoot(z, 1.0), rel=1e-9, abs=1e-12)
    assert row.Eu == pytest.approx(metrics.control_energy(t, u), rel=1e-9)
    assert row.Sr == pytest.approx(metrics.saturation_rate(u, c.controller.u_max, c.fitness.saturation_fraction))
    assert row.TV == pytest.approx(metrics.total_variation(u), rel=1e-9)


def test_batch_equals_one_at_a_time_bit_for_bit(problem):
    X = np.random.default_rng(3).uniform(*problem.bounds.T, (13, 6))
    batch = problem.raw_metrics(X)
    single = np.vstack([problem.raw_metrics(x) for x in X])
    np.testing.assert_array_equal(batch, single)


def test_plain_pid_is_ku_zero(problem):
    trace = problem.simulate([300, 0.5, 35, 3, 0.45, 0.0])
    assert np.all(trace.kp == 300) and np.all(trace.ki == 0.5) and np.all(trace.kd == 35)
