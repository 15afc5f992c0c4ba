"""Metric definitions on signals with known answers."""

import numpy as np
import pytest

from fpid.model import metrics


def test_itae_of_constant_and_linear_error():
    t = np.linspace(0, 4, 4001)
    assert metrics.itae(t, np.ones_like(t)) == pytest.approx(8.0, rel=1e-6)  # int t dt = T^2 / 2
    assert metrics.itae(t, -(4 - t)) == pytest.approx(4**3 / 6, rel=1e-5)  # int t (T - t) dt


def test_settling_time_of_an_exponential():
    t = np.linspace(0, 10, 100001)
    error = np.exp(-t)
    assert metrics.settling_time(t, error, 1.0) == pytest.approx(np.log(50), abs=1e-6)


def test_settling_time_edges():
    t = np.linspace(0, 1, 11)
    assert metrics.settling_time(t, np.zeros(11), 1.0) == 0.0
    assert metrics.settling_time(t, np.ones(11), 1.0) == 1.0


def test_overshoot_relative_and_clipped_at_zero():
    assert metrics.overshoot(np.array([0, 0.5, 1.2, 1.0]), 1.0) == pytest.approx(0.2)
    assert metrics.overshoot(np.array([0, 0.5, 0.9]), 1.0) == 0.0
    assert metrics.overshoot(np.array([0, -1.5, -2.3, -2.0]), -2.0) == pytest.approx(0.15)


def test_control_energy_of_held_samples():
    t = np.linspace(0, 2, 201)
    u = np.full(201, 3.0)
    assert metrics.control_energy(t, u) == pytest.approx(18.0)


def test_saturation_rate_counts_held_samples_near_the_limit():
    u = np.array([200, 190, 189, -195, 0, 0, 0, 0, 0, 0, 999])  # last sample is not held
    assert metrics.saturation_rate(u, 200.0, 0.95) == pytest.approx(0.3)


def test_total_variation_counts_travel_from_rest_over_held_samples():
    u = np.array([2.0, -1.0, -1.0, 3.0, 99.0])  # the last sample is not held
    assert metrics.total_variation(u) == pytest.approx(2 + 3 + 0 + 4)
