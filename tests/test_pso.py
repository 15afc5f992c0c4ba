"""PSO: pure update by hand, known functions, bounds, selection rules, pyswarms as a peer."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from fpid.problem.fitness import better
from fpid.tuning.pso import Swarm, neighbours, update


def test_update_with_fixed_random_numbers_by_hand():
    position = np.array([[1.0, 2.0]])
    velocity = np.array([[0.5, -0.5]])
    personal = np.array([[2.0, 2.0]])
    best = np.array([0.0, 4.0])
    r1 = np.array([[0.5, 0.25]])
    r2 = np.array([[0.1, 1.0]])
    new_position, new_velocity = update(position, velocity, personal, best, r1, r2, 0.7, 1.5, 2.0,
                                        np.array([10.0, 10.0]), np.array([-10.0, -10.0]), np.array([10.0, 10.0]))
    # v = 0.7 v + 1.5 r1 (p - x) + 2.0 r2 (g - x)
    expected_velocity = [0.7 * 0.5 + 1.5 * 0.5 * 1.0 + 2.0 * 0.1 * -1.0, 0.7 * -0.5 + 0 + 2.0 * 1.0 * 2.0]
    np.testing.assert_allclose(new_velocity[0], expected_velocity)
    np.testing.assert_allclose(new_position[0], position[0] + expected_velocity)


def test_velocity_clamp_and_clip_policy_zero_the_outward_velocity():
    position, velocity = update(np.array([[0.9]]), np.array([[5.0]]), np.array([[0.9]]), np.array([0.9]),
                                np.zeros((1, 1)), np.zeros((1, 1)), 1.0, 0, 0, np.array([0.5]),
                                np.array([0.0]), np.array([1.0]), "clip")
    assert position[0, 0] == 1.0 and velocity[0, 0] == 0.0


def test_reflect_policy_mirrors_at_the_bound():
    position, velocity = update(np.array([[0.9]]), np.array([[0.3]]), np.array([[0.9]]), np.array([0.9]),
                                np.zeros((1, 1)), np.zeros((1, 1)), 1.0, 0, 0, np.array([1.0]),
                                np.array([0.0]), np.array([1.0]), "reflect")
    assert position[0, 0] == pytest.approx(0.8) and velocity[0, 0] == pytest.approx(-0.3)


@settings(max_examples=40, deadline=None)
@given(seed=st.integers(0, 2**31 - 1), policy=st.sampled_from(["clip", "reflect"]))
def test_positions_never_leave_the_bounds(seed, policy):
    bounds = np.array([[-1.0, 2.0], [0.0, 0.0], [5.0, 50.0]])
    swarm = Swarm(bounds, 8, 20, np.random.default_rng(seed), bounds_policy=policy, velocity_clamp=0.9)
    for _ in range(20):
        X = swarm.ask()
        assert np.all(X >= bounds[:, 0]) and np.all(X <= bounds[:, 1])
        swarm.tell(np.random.default_rng(seed).normal(size=8), np.zeros(8))


def minimise(function, bounds, iterations=150, swarm_size=30, seed=0, **options):
    """Run the ask/tell loop on a plain function of X (n, d)."""
    swarm = Swarm(bounds, swarm_size, iterations, np.random.default_rng(seed), **options)
    for _ in range(iterations + 1):
        X = swarm.ask()
        swarm.tell(function(X), np.zeros(len(X)))
    return swarm


def sphere(X):
    return np.sum((X - 0.3) ** 2, axis=1)


def rosenbrock(X):
    return np.sum(100 * (X[:, 1:] - X[:, :-1] ** 2) ** 2 + (1 - X[:, :-1]) ** 2, axis=1)


def test_sphere_reaches_its_optimum():
    swarm = minimise(sphere, np.tile([-5.0, 5.0], (6, 1)))
    np.testing.assert_allclose(swarm.best_position, 0.3, atol=1e-3)
    assert swarm.best_fitness < 1e-6


def test_rosenbrock_reaches_its_optimum():
    swarm = minimise(rosenbrock, np.tile([-2.0, 2.0], (2, 1)), iterations=300, c1=1.5, c2=1.5)
    np.testing.assert_allclose(swarm.best_position, [1.0, 1.0], atol=2e-2)


def test_as_good_as_pyswarms_on_the_sphere():
    pyswarms = pytest.importorskip("pyswarms")
    bounds = np.tile([-5.0, 5.0], (6, 1))
    optimizer = pyswarms.single.GlobalBestPSO(30, 6, {"c1": 1.5, "c2": 1.5, "w": 0.7},
                                              bounds=(bounds[:, 0], bounds[:, 1]))
    np.random.seed(0)  # pyswarms only draws from the global generator
    peer, _ = optimizer.optimize(sphere, iters=150, verbose=False)
    ours = minimise(sphere, bounds).best_fitness
    assert ours <= max(peer, 1e-8) * 10


def test_same_seed_same_swarm():
    a = minimise(sphere, np.tile([-5.0, 5.0], (3, 1)), iterations=10, seed=4)
    b = minimise(sphere, np.tile([-5.0, 5.0], (3, 1)), iterations=10, seed=4)
    np.testing.assert_array_equal(a.best_position, b.best_position)


def test_feasibility_first_prefers_feasible_then_smaller_violation():
    fitness = np.array([5.0, 1.0, 1.0, 3.0])
    violation = np.array([0.0, 0.5, 0.2, 0.0])
    best_fitness = np.array([9.0, 0.1, 0.1, 2.0])
    best_violation = np.array([0.3, 0.0, 0.4, 0.0])
    assert better(fitness, violation, best_fitness, best_violation, "feasibility_first").tolist() == [
        True, False, True, False]
    assert better(fitness, violation, best_fitness, best_violation, "penalty").tolist() == [True, False, False, False]


@pytest.mark.parametrize("topology, size, width", [("global", 6, 6), ("ring", 7, 3), ("von_neumann", 12, 5)])
def test_neighbourhoods_hold_each_particle_and_are_symmetric(topology, size, width):
    members = neighbours(size, topology)
    assert members.shape == (size, width)
    for particle, row in enumerate(members):
        assert particle in row
        for other in row:
            assert particle in members[other]


def test_ring_follows_the_best_neighbour_not_the_global_best():
    swarm = Swarm(np.array([[0.0, 1.0]]), 5, 10, np.random.default_rng(0), topology="ring")
    swarm.position = np.linspace(0, 1, 5)[:, None]
    swarm.tell(np.array([5.0, 4.0, 3.0, 2.0, 1.0]), np.zeros(5))
    best = swarm.neighbourhood_best()[:, 0]
    # particle 0's neighbours are 4, 0, 1: particle 4 (J = 1) leads; particle 1's are 0, 1, 2: particle 2
    assert best[0] == 1.0 and best[1] == 0.5 and best[2] == 0.75


def test_a_stalled_swarm_restarts_all_but_its_best():
    swarm = Swarm(np.array([[0.0, 1.0], [0.0, 1.0]]), 4, 10, np.random.default_rng(0), restart_patience=2)
    swarm.tell(np.array([3.0, 1.0, 2.0, 4.0]), np.zeros(4))
    kept = swarm.personal_best[1].copy()
    swarm.tell(np.full(4, 9.0), np.zeros(4))
    assert swarm.stalled == 1
    swarm.tell(np.full(4, 9.0), np.zeros(4))  # second stalled iteration: restart
    assert swarm.stalled == 0 and swarm.best_index == 1
    np.testing.assert_array_equal(swarm.personal_best[1], kept)
    assert np.all(np.isinf(swarm.personal_fitness[[0, 2, 3]]))
    assert np.all(swarm.velocity[[0, 2, 3]] == 0.0)


def test_a_replayed_swarm_with_restarts_continues_bit_for_bit():
    """What a resume does: a swarm rebuilt from the seed and told the recorded values asks what the original asked."""
    def swarm():
        return Swarm(np.array([[-5.0, 5.0], [-5.0, 5.0]]), 6, 40, np.random.default_rng(2), restart_patience=3)

    def values(X):
        return np.round(np.sum(X ** 2, axis=1), 1)  # rounded: the swarm stalls often

    first, asked, told = swarm(), [], []
    while first.stalled == 0 or len(asked) < 3:  # interrupt part-way to a restart
        asked.append(first.ask())
        told.append(values(asked[-1]))
        first.tell(told[-1], np.zeros(6))
    straight = swarm()
    for _ in range(len(asked) + 20):
        straight.tell(values(straight.ask()), np.zeros(6))
    second = swarm()
    for X, J in zip(asked, told):
        np.testing.assert_array_equal(second.ask(), X)
        second.tell(J, np.zeros(6))
    for _ in range(20):
        second.tell(values(second.ask()), np.zeros(6))
    np.testing.assert_array_equal(second.position, straight.position)
    np.testing.assert_array_equal(second.personal_best, straight.personal_best)
