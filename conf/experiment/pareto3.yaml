# @package _global_
# Three objectives: tracking, energy and rudder travel (actuator wear).
defaults:
  - pareto
experiment_name: pareto3
optimizer:
  objectives: [ITAE, Eu, TV]
