dt: 0.001       # s, control and ZOH sample time
duration: 10.0  # s
step: 1.0       # m, depth command, from rest
step_time: 0.0  # s, time of the step on the simulation clock (metrics integrate from t = 0)
staircase: []   # [[time_s, depth_m], ...] replaces the step when given
disturbance:
  amplitude: 0.0   # rudder-equivalent units, wave-like sinusoid at the plant input
  frequency: 0.5   # Hz
  noise_std: 0.0   # m, Gaussian depth-sensor noise
