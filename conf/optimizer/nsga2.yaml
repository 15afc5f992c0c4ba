# pymoo's NSGA-II through its ask/tell interface: a Pareto front instead of one eq. 7 point.
name: nsga2
budget: 4000               # closed-loop evaluations: 50 generations of 80
constraints: feasibility_first  # G <= 0: OS within fitness.overshoot_tolerance, Sr within fitness.saturation_tolerance
pop_size: 80
objectives: [ITAE, Eu]     # two or three of ITAE, Ts, OS, Eu, Sr, TV, all minimised
include_baseline: true
