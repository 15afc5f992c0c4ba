# @package _global_
# Robust tuning (issue 11): the paper's problem tuned over the plant's uncertainty and a range of depth changes.
# Every candidate runs in 25 conditions in one kernel batch: the run's own (nominal plant, 1 m step) and the
# 8 corners of +-30 % on the gain and both denominator coefficients at steps of 0.5, 1 and 2 m. Each condition
# is normalised by the baseline fuzzy PID under it; the energy, saturation and stability constraints hold in
# every one. The run also tunes the same controller on the nominal condition only (same seed), so that
# `python -m analysis.robustness RUN` can compare the two over the whole grid.
defaults:
  - paper
experiment_name: robust
controller:
  command_rate: 2.0              # m/s: keeps the baseline stable with OS < 5 % up to 10 m (README, robust tuning)
  anti_windup: back_calculation  # the integral term tracks u - raw while saturated
  tracking_time: 1.0             # s
fitness:
  aggregate: cvar                # the mean over the worst 20 % of the conditions (5 of 25)
  cvar_alpha: 0.2
  scenarios:
    - {}                            # the run's own condition
    - {gain: -0.3, den_s3: -0.3, den_s2: -0.3, step: 0.5}
    - {gain: -0.3, den_s3: -0.3, den_s2: 0.3, step: 0.5}
    - {gain: -0.3, den_s3: 0.3, den_s2: -0.3, step: 0.5}
    - {gain: -0.3, den_s3: 0.3, den_s2: 0.3, step: 0.5}
    - {gain: 0.3, den_s3: -0.3, den_s2: -0.3, step: 0.5}
    - {gain: 0.3, den_s3: -0.3, den_s2: 0.3, step: 0.5}
    - {gain: 0.3, den_s3: 0.3, den_s2: -0.3, step: 0.5}
    - {gain: 0.3, den_s3: 0.3, den_s2: 0.3, step: 0.5}
    - {gain: -0.3, den_s3: -0.3, den_s2: -0.3, step: 1.0}
    - {gain: -0.3, den_s3: -0.3, den_s2: 0.3, step: 1.0}
    - {gain: -0.3, den_s3: 0.3, den_s2: -0.3, step: 1.0}
    - {gain: -0.3, den_s3: 0.3, den_s2: 0.3, step: 1.0}
    - {gain: 0.3, den_s3: -0.3, den_s2: -0.3, step: 1.0}
    - {gain: 0.3, den_s3: -0.3, den_s2: 0.3, step: 1.0}
    - {gain: 0.3, den_s3: 0.3, den_s2: -0.3, step: 1.0}
    - {gain: 0.3, den_s3: 0.3, den_s2: 0.3, step: 1.0}
    - {gain: -0.3, den_s3: -0.3, den_s2: -0.3, step: 2.0}
    - {gain: -0.3, den_s3: -0.3, den_s2: 0.3, step: 2.0}
    - {gain: -0.3, den_s3: 0.3, den_s2: -0.3, step: 2.0}
    - {gain: -0.3, den_s3: 0.3, den_s2: 0.3, step: 2.0}
    - {gain: 0.3, den_s3: -0.3, den_s2: -0.3, step: 2.0}
    - {gain: 0.3, den_s3: -0.3, den_s2: 0.3, step: 2.0}
    - {gain: 0.3, den_s3: 0.3, den_s2: -0.3, step: 2.0}
    - {gain: 0.3, den_s3: 0.3, den_s2: 0.3, step: 2.0}
