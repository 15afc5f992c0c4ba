# pymoo's CMA-ES (the cma package) through its ask/tell interface, in the unit box of the bounds.
name: cmaes
budget: 1530
constraints: penalty       # penalty only: CMA-ES sees one objective
sigma: 0.3                 # initial step size, fraction of each parameter's range
popsize: null              # null: CMA's default 4 + 3 ln 6 = 9 per generation
restarts: 9                # IPOP: restart with a doubled population when CMA-ES converges, until the budget ends
include_baseline: true     # the search starts at the baseline (else at the centre of the bounds)
