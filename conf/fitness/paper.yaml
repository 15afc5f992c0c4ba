# Paper eq. 7: J = 1.0 ITAE_n + 0.10 Eu_n + 1.2 OS_pen + 0.6 Ts_s + 3.0 Sr + E_pen
weights:
  itae: 1.0
  energy: 0.10
  overshoot: 1.2
  settling_time: 0.6
  saturation: 3.0
overshoot_tolerance: 0.02    # OS_pen = max(0, OS - 0.02)
energy_tolerance: 0.02       # violation when Eu > (1 + 0.02) Eu_baseline
saturation_tolerance: 0.001  # violation when Sr > Sr_baseline + 0.001; null disables
penalty: 1000.0              # E_pen = penalty * violation
settling_band: 0.02          # Ts band, fraction of the final command
saturation_fraction: 0.95    # Sr counts |u| >= 0.95 u_max
saturation_measure: samples  # Sr in J, the baseline's and the cap: samples (the share counted) | soft (each held
                             # sample weighted clip((|u| - 0.95 u_max) / (u_max - 0.95 u_max), 0, 1), continuous in theta)
settling_time_scale: null    # s; null scales Ts by the baseline fuzzy PID's Ts
divergence_penalty: 1.0e6    # J of a diverging loop
# Robust tuning: conditions evaluated for every candidate, each normalised by the baseline under it.
scenarios: []                # [{gain: -0.3, den_s3: 0.3, den_s2: 0.0, step: 2.0, disturbance: 0.0}, ...]; [] : the run's own
aggregate: mean              # mean | worst | cvar over the scenarios' objectives
cvar_alpha: 0.2              # cvar: the mean over the worst alpha share of the scenarios
