"""The conditions a candidate is simulated in: command, disturbance and noise sequences, stacked plants."""

import dataclasses
from dataclasses import dataclass

import numpy as np

from fpid.model.plant import DiscretePlant, deviate, discretise
from fpid.settings.fitness import SCENARIO_KEYS
from fpid.settings.sections import ControllerSettings, SimSettings
from fpid.settings.settings import Settings


def random_streams(seed: int) -> tuple[np.random.Generator, np.random.Generator]:
    """Independent generators for the swarm and for sensor noise, both drawn from seed."""
    swarm, noise = np.random.SeedSequence(seed).spawn(2)
    return np.random.default_rng(swarm), np.random.default_rng(noise)


def times(sim: SimSettings) -> np.ndarray:
    """Sample times t_k = k dt (s), k = 0..N."""
    return np.arange(sim.samples) * sim.dt


def reference(sim: SimSettings) -> np.ndarray:
    """Depth command (m): 0 until sim.step_time, then sim.step; or the staircase's [time, depth] stages."""
    t = times(sim)
    command = np.zeros(t.shape)
    if not sim.staircase:
        command[t >= sim.step_time - 1e-12] = sim.step
        return command
    for start, depth in sim.staircase:
        command[t >= start - 1e-12] = depth
    return command


def disturbance(sim: SimSettings) -> np.ndarray:
    """Wave-like input disturbance (rudder units): amplitude * sin(2 pi f t)."""
    return sim.disturbance_amplitude * np.sin(2.0 * np.pi * sim.disturbance_frequency * times(sim))


def noise(sim: SimSettings, generator: np.random.Generator) -> np.ndarray:
    """Gaussian depth-sensor noise (m) with standard deviation sim.noise_std."""
    if sim.noise_std == 0.0:
        return np.zeros(sim.samples)
    return generator.normal(0.0, sim.noise_std, sim.samples)


def shaped_command(reference_: np.ndarray, dt: float, controller: ControllerSettings) -> np.ndarray:
    """The command the controller tracks (m): reference rate-limited to command_rate, then first-order prefiltered.

    Rate limit: c_k = c_k-1 + clip(r_k - c_k-1, +-rate dt) from c = 0 at rest, as Simulink's Rate Limiter.
    Prefilter: exact zero-order-hold sampling of 1 / (T s + 1): y_k+1 = a y_k + (1 - a) c_k, a = exp(-dt / T).
    """
    command = np.array(reference_, dtype=float)
    if controller.command_rate is not None:
        limit, previous = controller.command_rate * dt, 0.0
        for k, value in enumerate(command):
            previous += min(max(value - previous, -limit), limit)
            command[k] = previous
    if controller.prefilter is not None:
        decay, state = np.exp(-dt / controller.prefilter), 0.0
        for k, value in enumerate(command):
            command[k] = state
            state = decay * state + (1.0 - decay) * value
    return command


@dataclass(frozen=True)
class Conditions:
    """Stacked conditions (S of them, the run's own first): plants A (S, m, m), B, C (S, m); signals (S, N).

    scenario_index[i] is the condition of fitness.scenarios[i] (0: the run's own; equal scenarios share one).
    """

    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    references: np.ndarray  # m, what the metrics measure
    commands: np.ndarray  # m, what the controller tracks (the reference, shaped when the run shapes it)
    disturbances: np.ndarray  # rudder units at the plant input
    scenario_index: tuple


def _scenario_condition(settings: Settings, scenario: dict) -> tuple[dict, SimSettings]:
    """A scenario's plant deviations (without zeros) and its simulation settings (step, disturbance amplitude)."""
    s = settings
    deviation = {k: v for k, v in scenario.items() if k not in SCENARIO_KEYS and v != 0.0}
    sim = dataclasses.replace(s.sim, step=scenario.get("step", s.sim.step),
                              disturbance_amplitude=scenario.get("disturbance", s.sim.disturbance_amplitude))
    return deviation, sim


def build_conditions(settings: Settings, plant: DiscretePlant) -> Conditions:
    """The run's own condition, then each distinct fitness scenario that differs from it."""
    s = settings
    plants, references, disturbances = [plant], [reference(s.sim)], [disturbance(s.sim)]
    keys = [None]  # condition 0 is the run's own, matched by `nominal`
    index = []
    for scenario in s.fitness.scenarios:
        deviation, sim = _scenario_condition(s, scenario)
        key = (tuple(sorted(deviation.items())), sim.step, sim.disturbance_amplitude)
        nominal = (deviation == {} and sim.step == s.sim.step
                   and sim.disturbance_amplitude == s.sim.disturbance_amplitude)
        if nominal or key in keys:
            index.append(0 if nominal else keys.index(key))
            continue
        index.append(len(keys))
        keys.append(key)
        plants.append(discretise(*deviate(s.plant.num, s.plant.den, deviation), s.sim.dt))
        references.append(reference(sim))
        disturbances.append(disturbance(sim))

    def stacked(arrays):
        return np.ascontiguousarray(np.stack(arrays))

    return Conditions(A=stacked([p.A for p in plants]), B=stacked([p.B for p in plants]),
                      C=stacked([p.C for p in plants]), references=stacked(references),
                      commands=stacked([shaped_command(r, s.sim.dt, s.controller) for r in references]),
                      disturbances=stacked(disturbances), scenario_index=tuple(index))
