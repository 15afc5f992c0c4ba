# pymoo's differential evolution through its ask/tell interface.
name: de
budget: 1530
constraints: penalty       # penalty (eq. 7 J as the objective) | feasibility_first (J without penalty, G = violation)
pop_size: 30
variant: DE/rand/1/bin
crossover: 0.9             # CR
weight: 0.8                # F
include_baseline: true     # the baseline is one of the initial population
