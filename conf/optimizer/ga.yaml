# pymoo's genetic algorithm (SBX crossover, polynomial mutation) through its ask/tell interface.
name: ga
budget: 1530
constraints: penalty       # penalty | feasibility_first (pymoo's constrained tournament and survival)
pop_size: 30
include_baseline: true
