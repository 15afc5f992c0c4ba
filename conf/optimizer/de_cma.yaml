# pymoo's DE over the box, then CMA-ES hops (the cmaes library): local runs from the best point so far, the step cycling.
# Defaults from seeds 0-49 of the paper problem (issue 20): within J*(1 + 1e-3) in 48/50 at 7650 evaluations,
# within 1e-2 in 47/50 at 3060 and 50/50 at 6120. Reliable, not certain: a run whose DE phase ends near the
# plain-PID basin can stay there (the hops are local; README, "The optimum every time").
name: de_cma
budget: 7650               # closed-loop evaluations; the schedule does not depend on it (a longer run starts the same)
constraints: penalty       # penalty only: the hops rank by eq. 7 J
de_evaluations: 1530       # the global DE phase (whole generations of pop_size), then the hops
pop_size: 30               # DE's population, as optimizer=de
variant: DE/rand/1/bin
crossover: 0.9             # CR
weight: 0.8                # F
include_baseline: true     # the baseline is one of DE's first population
hop_popsize: 12            # CMA-ES candidates per generation (one batch)
hop_evaluations: 1200      # at most, per hop (whole generations); the library may stop a hop earlier (should_stop)
steps: [0.1, 0.03, 0.2, 0.01]  # each hop's initial step, fraction of each range, in turn
