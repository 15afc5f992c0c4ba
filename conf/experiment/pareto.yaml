# @package _global_
# The paper problem as a trade-off: NSGA-II over ITAE and control energy, overshoot and saturation as constraints.
defaults:
  - paper
  - override /optimizer: nsga2
experiment_name: pareto
