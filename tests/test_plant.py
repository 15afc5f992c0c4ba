"""Plant: exact ZOH discretisation against python-control, deviations, bad transfer functions."""

import control
import numpy as np
import pytest

from fpid.model.plant import check_transfer_function, deviate, discretise

NUM = [0.3559, 5.226, 35.2459]
DEN = [1.0, 10.0997, 8.3879, 0.0, 0.0]


def simulate(plant, u):
    """z[k] for the held input sequence u on the discrete plant."""
    x = np.zeros(plant.A.shape[0])
    z = []
    for value in u:
        z.append(plant.C @ x)
        x = plant.A @ x + plant.B * value
    return np.array(z)


@pytest.mark.parametrize("dt", [0.001, 0.01, 0.05])
def test_discretised_response_matches_python_control(dt):
    t = np.arange(400) * dt
    u = np.where(t < 100 * dt, 1.0, -0.5) + 0.3 * np.sin(3 * t)
    # sample python-control's own state-space realisation: its sampled *transfer function* loses
    # ~1e-5 relative accuracy at dt = 1 ms (poles crowd z = 1), checked against a 40-digit ZOH
    reference = control.sample_system(control.ss(control.tf(NUM, DEN)), dt, method="zoh")
    _, expected = control.forced_response(reference, T=t, U=u)
    ours = simulate(discretise(NUM, DEN, dt), u)
    np.testing.assert_allclose(ours, expected, rtol=1e-7, atol=1e-10)


def test_deviation_scales_gain_and_denominator_coefficients():
    num, den = deviate(NUM, DEN, {"gain": 0.2, "den_s3": -0.1, "den_s2": 0.3})
    np.testing.assert_allclose(num, np.array(NUM) * 1.2)
    np.testing.assert_allclose(den, [1.0, 10.0997 * 0.9, 8.3879 * 1.3, 0.0, 0.0])


@pytest.mark.parametrize("deviation, key", [({"den_s4": 0.1}, "den_s4"), ({"mass": 0.1}, "mass"),
                                            ({"den_s1": 0.1}, "den_s1"), ({"den_s0": 0.1}, "den_s0"),
                                             ({"gain": -1.5}, "gain")])
def test_bad_deviation_names_its_key(deviation, key):
    with pytest.raises(ValueError, match=f"plant.deviation.{key}"):
        deviate(NUM, DEN, deviation)


@pytest.mark.parametrize("num, den, key", [
    (NUM, [0.0, 0.0], "plant.den"),
    (NUM, [], "plant.den"),
    ([1.0, 2.0, 3.0], [1.0, 2.0], "plant.num"),
    ([1.0, 2.0], [1.0, 2.0], "plant.num"),
    ([0.0], [1.0, 2.0], "plant.num"),
    ([1.0, float("nan")], [1.0, 2.0, 3.0], "plant.num"),
])
def test_improper_or_degenerate_transfer_function_is_refused(num, den, key):
    with pytest.raises(ValueError, match=key):
        check_transfer_function(num, den)


@pytest.mark.parametrize("dt", [0.001, 0.01])
def test_our_discretisation_is_scipys_bit_for_bit(dt):
    from scipy import signal

    A, B, C, D = signal.tf2ss(NUM, DEN)
    Ad, Bd, Cd, _, _ = signal.cont2discrete((A, B, C, D), dt, method="zoh")
    ours = discretise(NUM, DEN, dt)
    np.testing.assert_array_equal(ours.A, Ad)
    np.testing.assert_array_equal(ours.B, Bd[:, 0])
    np.testing.assert_array_equal(ours.C, Cd[0])
