"""Our PSO (fpid.tuning.pso.Swarm) as an optimizer: one swarm a batch."""

import numpy as np

from fpid.tuning.pso import Swarm


class ParticleSwarm:
    """PSO with budget // swarm_size swarms; the inertia falls over the moves between them."""

    replayable = True

    def __init__(self, problem, settings, generator):
        o = settings.options
        moves = max(1, settings.budget // o.swarm_size) - 1
        self.swarm = Swarm(problem.bounds, o.swarm_size, moves, generator, inertia=(o.inertia_start, o.inertia_end),
                           c1=o.c1, c2=o.c2, velocity_clamp=o.velocity_clamp, bounds_policy=o.bounds_policy,
                           constraints=settings.constraints, start=problem.baseline if o.include_baseline else None,
                           topology=o.topology, restart_patience=o.restart_patience)

    def ask(self):
        """The swarm's positions (a copy)."""
        return self.swarm.ask()

    def tell(self, scored) -> None:
        """Move the swarm after its positions were scored (J and violation of each)."""
        self.swarm.tell(np.asarray(scored["J"]), np.asarray(scored["violation"]))
