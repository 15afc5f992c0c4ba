swarm_size: 30
iterations: 50
inertia:            # linearly decreasing over the iterations
  start: 0.9
  end: 0.4
c1: 1.5
c2: 1.5
velocity_clamp: 0.2        # fraction of each parameter's range
bounds_policy: clip        # clip (and zero that velocity) | reflect
selection: penalty         # penalty (eq. 7) | feasibility_first
include_baseline: true     # particle 0 starts at the paper's baseline
topology: global           # global | ring (i-1, i, i+1) | von_neumann (2-D torus): whose best each particle follows
restart_patience: null     # iterations without a better global best before all other particles restart; null: never
bounds:
  kp0: [50.0, 600.0]
  ki0: [0.0, 5.0]
  kd0: [5.0, 100.0]
  ke: [0.1, 10.0]
  kec: [0.01, 5.0]
  ku: [0.0, 3.0]
