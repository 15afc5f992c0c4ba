# @package _global_
# The paper's experiment: a 1 m step at t = 1 s (Simulink's default step time), eq. 7 fitness, PSO
# over the six parameters. The controller's open choices come from `python -m analysis.calibrate`:
# runs/calibrate/report.md, "Chosen" (fitted to the paper's baseline row, then its tuned row).
experiment_name: paper
sim:
  step_time: 1.0           # s: the paper's clock starts 1 s before the step (calibrate report)
controller:
  u_max: 222.5             # calibrate report, pinned by the baseline row (212.5..237.5 keep its targets)
  ke: 5.525                # 1/m, calibrate report (loose: 4.06..10)
  kec: 0.6734              # s/m, calibrate report (loose: 0.49..1.30)
  derivative_filter: 0.01176  # s, calibrate report (pinned: 0.0108..0.0120)
  derivative_kick: true    # calibrate report: the step kicks de/dt, as Simulink's PID block on e does
  output_scales:
    kp: 38.66              # calibrate report (loose: 30..40)
    ki: 0.1859             # calibrate report (free: the baseline row does not see it)
    kd: 1.48               # calibrate report (pinned: 1.25..1.75)
