"""Command, disturbance and sensor-noise sequences on the simulation grid."""

import numpy as np

from fpid.config import ControllerSettings, SimSettings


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
