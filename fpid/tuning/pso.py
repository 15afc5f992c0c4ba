"""The paper's PSO: a pure update step with injectable random numbers, neighbourhoods, and an ask/tell swarm."""

import numpy as np

from fpid.problem.fitness import better, rank
from fpid.settings.options import TOPOLOGIES


def update(position, velocity, personal_best, global_best, r1, r2, inertia, c1, c2, velocity_limit,
           lower, upper, policy: str = "clip"):
    """One PSO step; returns (position, velocity) inside [lower, upper] per the bounds policy."""
    velocity = inertia * velocity + c1 * r1 * (personal_best - position) + c2 * r2 * (global_best - position)
    velocity = np.clip(velocity, -velocity_limit, velocity_limit)
    position = position + velocity
    if policy == "clip":
        outside = (position < lower) | (position > upper)
        position = np.clip(position, lower, upper)
        velocity = np.where(outside, 0.0, velocity)
    elif policy == "reflect":
        below, above = position < lower, position > upper
        position = np.where(below, 2 * lower - position, np.where(above, 2 * upper - position, position))
        position = np.clip(position, lower, upper)
        velocity = np.where(below | above, -velocity, velocity)
    else:
        raise ValueError(f"optimizer.bounds_policy: expected clip or reflect, got {policy!r}")
    return position, velocity


def neighbours(swarm_size: int, topology: str) -> np.ndarray:
    """Indices (n, k) of each particle's neighbourhood, itself included: all, ring (i-1, i, i+1), or a 2-D torus."""
    index = np.arange(swarm_size)
    if topology == "global":
        return np.tile(index, (swarm_size, 1))
    if topology == "ring":
        return np.stack([(index - 1) % swarm_size, index, (index + 1) % swarm_size], axis=1)
    if topology == "von_neumann":
        columns = max(1, int(np.floor(np.sqrt(swarm_size))))
        while swarm_size % columns:
            columns -= 1
        rows = swarm_size // columns
        row, column = divmod(index, columns)
        return np.stack([index, ((row - 1) % rows) * columns + column, ((row + 1) % rows) * columns + column,
                         row * columns + (column - 1) % columns, row * columns + (column + 1) % columns], axis=1)
    raise ValueError(f"optimizer.topology: expected one of {', '.join(TOPOLOGIES)}, got {topology!r}")


class Swarm:
    """Ask/tell PSO over box bounds (d, 2); `iteration` counts completed tells."""

    def __init__(self, bounds, swarm_size, iterations, generator, *, inertia=(0.9, 0.4), c1=1.5, c2=1.5,
                 velocity_clamp=0.2, bounds_policy="clip", constraints="penalty", start=None, topology="global",
                 restart_patience=None):
        self.lower, self.upper = np.asarray(bounds, dtype=float).T
        self.iterations = iterations
        self.inertia = inertia
        self.c1, self.c2 = c1, c2
        self.velocity_limit = velocity_clamp * (self.upper - self.lower)
        self.policy = bounds_policy
        self.constraints = constraints
        self.generator = generator
        self.neighbourhood = neighbours(swarm_size, topology)
        shape = (swarm_size, self.lower.size)
        self.position = generator.uniform(self.lower, self.upper, shape)
        if start is not None:
            self.position[0] = np.clip(start, self.lower, self.upper)
        self.velocity = np.zeros(shape)
        self.personal_best = self.position.copy()
        self.personal_fitness = np.full(swarm_size, np.inf)
        self.personal_violation = np.full(swarm_size, np.inf)
        self.iteration = 0
        self.restart_patience = restart_patience
        self.stalled = 0  # iterations since the global best last improved

    @property
    def best_index(self) -> int:
        """Index of the global best personal best."""
        return int(rank(self.personal_fitness, self.personal_violation, self.constraints)[0])

    @property
    def best_position(self) -> np.ndarray:
        """The global best parameters."""
        return self.personal_best[self.best_index].copy()

    @property
    def best_fitness(self) -> float:
        """J of the global best."""
        return float(self.personal_fitness[self.best_index])

    def neighbourhood_best(self) -> np.ndarray:
        """Each particle's best neighbour's personal best (n, d); every row the global best for 'global'."""
        best = np.empty(self.neighbourhood.shape[0], dtype=int)
        for particle, members in enumerate(self.neighbourhood):
            order = rank(self.personal_fitness[members], self.personal_violation[members], self.constraints)
            best[particle] = members[order[0]]
        return self.personal_best[best]

    def ask(self) -> np.ndarray:
        """Positions to evaluate now (a copy)."""
        return self.position.copy()

    def tell(self, fitness, violation) -> None:
        """Take the evaluated fitness and violation of ask()'s positions, then move the swarm."""
        fitness = np.asarray(fitness, dtype=float)
        violation = np.asarray(violation, dtype=float)
        previous_best = self.best_fitness
        improved = better(fitness, violation, self.personal_fitness, self.personal_violation, self.constraints)
        self.personal_best[improved] = self.position[improved]
        self.personal_fitness[improved] = fitness[improved]
        self.personal_violation[improved] = violation[improved]
        fraction = self.iteration / max(1, self.iterations - 1)
        inertia = self.inertia[0] + (self.inertia[1] - self.inertia[0]) * min(1.0, fraction)
        r1 = self.generator.random(self.position.shape)
        r2 = self.generator.random(self.position.shape)
        self.position, self.velocity = update(
            self.position, self.velocity, self.personal_best, self.neighbourhood_best(), r1, r2, inertia,
            self.c1, self.c2, self.velocity_limit, self.lower, self.upper, self.policy,
        )
        self.iteration += 1
        self.stalled = 0 if self.best_fitness < previous_best * (1 - 1e-6) else self.stalled + 1
        if self.restart_patience and self.stalled >= self.restart_patience:
            self.scatter()

    def scatter(self) -> None:
        """Restart on stagnation: every particle but the global best anew, uniform in the bounds, memory cleared."""
        keep = self.best_index
        others = np.arange(self.position.shape[0]) != keep
        self.position[others] = self.generator.uniform(self.lower, self.upper, (int(others.sum()), self.lower.size))
        self.velocity[others] = 0.0
        self.personal_best[others] = self.position[others]
        self.personal_fitness[others] = np.inf
        self.personal_violation[others] = np.inf
        self.stalled = 0
