# @package _global_
# The paper's experiment: a 1 m step, eq. 7 fitness, PSO over the six parameters.
experiment_name: paper
