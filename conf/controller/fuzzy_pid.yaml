# Fuzzy PID: K = K0 + dK * ku * output_scale, dK in [-3, 3] from the Mamdani layer.
kp0: 300.0      # paper V-A
ki0: 0.5        # paper V-A
kd0: 35.0       # paper V-A
ke: 3.0         # 1/m: a 1 m error reaches the edge of the [-3, 3] universe (our choice)
kec: 0.45       # s/m: 3 / peak |de/dt| of the plain PID (6.7 m/s) (our choice)
ku: 1.0         # output factor (our choice); ku = 0 is the plain PID
output_scales:  # full-scale correction 3*scale: 10 % of Kp0, 60 % of Ki0, 17 % of Kd0 (our choice)
  kp: 10.0
  ki: 0.1
  kd: 2.0
u_max: 200.0            # rudder saturation, same units as u (our choice)
derivative_filter: 0.01 # s, first-order filter on de/dt (Simulink's default N = 100)
derivative_kick: false  # false: command steps bypass de/dt (no kick); true: de/dt of e, as Simulink's PID block
# Large steps (both off here, so the paper's table does not move; both on in +experiment=robust).
command_rate: null      # m/s, rate limit on the depth command; null: off
prefilter: null         # s, first-order prefilter on the (rate-limited) command; null: off
anti_windup: conditional  # conditional: hold the integral while saturated and e pushes on; or back_calculation
tracking_time: 1.0      # s, back_calculation's tracking time Tt (the integral term follows u - raw with 1/Tt)
