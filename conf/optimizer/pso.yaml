# Our particle swarm, the paper's method. The budget counts closed-loop evaluations: 30 particles x 51 swarms.
name: pso
budget: 1530
constraints: penalty       # penalty (eq. 7 J) | feasibility_first (a feasible point beats any infeasible one)
swarm_size: 30
inertia:                   # linearly decreasing over the swarm's moves
  start: 0.9
  end: 0.4
c1: 1.5
c2: 1.5
velocity_clamp: 0.2        # fraction of each parameter's range
bounds_policy: clip        # clip (and zero that velocity) | reflect
include_baseline: true     # particle 0 starts at the paper's baseline
topology: global           # global | ring (i-1, i, i+1) | von_neumann (2-D torus): whose best each particle follows
restart_patience: null     # swarms without a better global best before all other particles restart; null: never
