# Scrambled Sobol points over the bounds (scipy.stats.qmc): the reference any optimizer must beat.
name: random
budget: 1530
constraints: penalty       # penalty | feasibility_first: only which point is reported best
batch_size: 30
include_baseline: true
