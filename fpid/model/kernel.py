"""Batched closed loop: fuzzy PID on candidates x scenarios of the discrete plant, metrics on the fly (numba)."""

from typing import NamedTuple

import numpy as np
from numba import njit

from fpid.model.fuzzy import infer_scalar
from fpid.names import DIVERGED, EU, ITAE, OS, SR, SR_SOFT, STABLE, TS, TV

DIVERGENCE_BOUND = 1e6
COMMAND_BOUND = 1e300  # an unsaturated command beyond this (or NaN) counts as divergence
LANES = 8  # particles stepped together, so their independent dependency chains overlap in the CPU
TAIL_SHARE = 0.2  # the last fifth of the simulation, where a stable response no longer oscillates
TAIL_CROSSINGS = 2  # sign changes of the error in the tail (after leaving the band there) that mean oscillation


class KernelSettings(NamedTuple):
    """The controller's and the metrics' scalar settings, in the order both kernels take them after the rule table."""

    output_scales: np.ndarray  # (3,): dKp, dKi, dKd correction scales
    dt: float  # s
    u_max: float  # rudder units
    derivative_filter: float  # s, first-order filter time constant on de/dt
    saturation_fraction: float  # Sr counts |u| >= this share of u_max
    settling_band: float  # Ts band, share of the final command
    derivative_kick: bool  # a command step kicks de/dt
    back_calculation: bool  # anti-windup: back-calculation (else conditional integration)
    tracking_time: float  # s, back-calculation's tracking time


@njit(cache=True, inline="always")
def integrate(integral, error, raw, u, u_max, ki, dt, back_calculation, tracking_time):
    """The integral of e (m s) after one step: conditional integration, or back-calculation with tracking time (s)."""
    if back_calculation:
        if ki != 0.0:  # move the term ki * integral by (u - raw) dt / tracking_time
            return integral + error * dt + (u - raw) * dt / (ki * tracking_time)
        return integral + error * dt
    if abs(raw) >= u_max and error * raw > 0.0:  # saturated and e pushes further: hold
        return integral
    return integral + error * dt


@njit(cache=True, inline="always")
def saturation_depth(size, level, band):
    """How far |u| = size is into the band from level to u_max (band = u_max - level), clipped to 0..1.

    1 exactly at u_max (band / band), so it counts a fully saturated sample as Sr does; with no band
    (saturation_fraction >= 1) it is Sr's count, 1 at or above the level. No branch: the SIMD kernel inlines it.
    """
    depth = min(max((size - level) / (band if band > 0.0 else 1.0), 0.0), 1.0)
    counted = 1.0 if size >= level else 0.0
    return depth if band > 0.0 else counted


@njit(cache=True, inline="always")
def command_scale(measured, settling_band):
    """Final command (m), its size for OS (m), the settling band (m), its sign and the divergence bound (m)."""
    final = measured[measured.shape[0] - 1]
    scale = abs(final) if final != 0.0 else 1.0
    return final, scale, settling_band * scale, 1.0 if final >= 0.0 else -1.0, DIVERGENCE_BOUND * max(1.0, scale)


@njit(cache=True, inline="always")
def final_metrics(row, itae, peak, energy, travel, saturated, soft, diverged, last_outside, error_outside,
                  error_after, crossings, band, scale, dt, n_samples, tail_start):
    """The nine raw metrics (fpid.names.RAW_METRICS) of one particle into row (9,) from its accumulators."""
    unsettled = diverged or last_outside == n_samples - 1
    if unsettled:
        settling = (n_samples - 1) * dt
    elif last_outside < 0:
        settling = 0.0
    else:
        settling = (last_outside + (error_outside - band) / (error_outside - error_after)) * dt
    oscillating = last_outside >= tail_start and crossings >= TAIL_CROSSINGS
    row[ITAE] = itae
    row[TS] = settling
    row[OS] = max(0.0, peak) / scale
    row[EU] = energy
    row[SR] = saturated / (n_samples - 1)
    row[DIVERGED] = 1.0 if diverged else 0.0
    row[TV] = travel
    row[STABLE] = 0.0 if unsettled or oscillating else 1.0
    row[SR_SOFT] = soft / (n_samples - 1)


@njit(cache=True)
def closed_loop(theta, A, B, C, table, scales, dt, u_max, filter_time, saturation_fraction, settling_band,
                derivative_kick, back_calculation, tracking_time, command, reference, disturbance, noise,
                metrics, traces):
    """Simulate theta (n, 6) in S scenarios (A (S, m, m), B and C (S, m), command, reference and disturbance (S, N)).

    The controller tracks command[s] and sees noise (N,); the metrics measure reference[s]. Metrics (n, S, 9) out;
    traces (n | 0, N, 9) out for scenario 0.
    """
    n_particles = theta.shape[0]
    n_scenarios = reference.shape[0]
    n_samples = reference.shape[1]
    n_states = A.shape[1]
    record = traces.shape[0] == n_particles
    saturation_level = saturation_fraction * u_max
    saturation_band = u_max - saturation_level
    tail_start = n_samples - 1 - int(TAIL_SHARE * (n_samples - 1))
    filter_gain = 1.0 / (filter_time + dt)
    corrections = np.zeros((LANES, 3))
    x = np.zeros((LANES, n_states))
    x_next = np.zeros(n_states)
    integral = np.zeros(LANES)
    rate = np.zeros(LANES)
    error_previous = np.zeros(LANES)
    itae = np.zeros(LANES)
    energy = np.zeros(LANES)
    travel = np.zeros(LANES)
    held = np.zeros(LANES)  # the last held rudder command; 0 at rest before t = 0
    saturated = np.zeros(LANES, dtype=np.int64)
    soft = np.zeros(LANES)
    peak = np.zeros(LANES)
    last_outside = np.zeros(LANES, dtype=np.int64)
    error_outside = np.zeros(LANES)
    error_after = np.zeros(LANES)
    weighted_previous = np.zeros(LANES)
    sign_previous = np.zeros(LANES)
    crossings = np.zeros(LANES, dtype=np.int64)
    diverged = np.zeros(LANES, dtype=np.bool_)
    for s in range(n_scenarios):
        As, Bs, Cs = A[s], B[s], C[s]
        target, measured, drive_extra = command[s], reference[s], disturbance[s]
        final, scale, band, direction, bound = command_scale(measured, settling_band)
        for first in range(0, n_particles, LANES):
            lanes = min(LANES, n_particles - first)
            for lane in range(lanes):
                x[lane, :] = 0.0
                integral[lane] = 0.0
                rate[lane] = 0.0
                error_previous[lane] = -noise[0]  # at rest before t = 0: command 0, depth 0
                itae[lane] = 0.0
                energy[lane] = 0.0
                travel[lane] = 0.0
                held[lane] = 0.0
                saturated[lane] = 0
                soft[lane] = 0.0
                peak[lane] = 0.0
                last_outside[lane] = -1
                error_outside[lane] = 0.0
                error_after[lane] = 0.0
                weighted_previous[lane] = 0.0
                sign_previous[lane] = 0.0
                crossings[lane] = 0
                diverged[lane] = False
            target_previous = 0.0
            for k in range(n_samples):
                t = k * dt
                last_sample = k == n_samples - 1
                jump = 0.0 if derivative_kick else target[k] - target_previous  # kept out of de/dt
                target_previous = target[k]
                for lane in range(lanes):
                    if diverged[lane]:
                        continue
                    p = first + lane
                    z = 0.0
                    for i in range(n_states):
                        z += Cs[i] * x[lane, i]
                    if not (abs(z) <= bound):
                        diverged[lane] = True
                        continue
                    true_error = measured[k] - z
                    error = target[k] - z - noise[k]
                    if jump != 0.0:
                        error_previous[lane] += jump
                    derivative = (filter_time * rate[lane] + error - error_previous[lane]) * filter_gain
                    rate[lane] = derivative
                    error_previous[lane] = error
                    out = corrections[lane]
                    infer_scalar(theta[p, 3] * error, theta[p, 4] * derivative, table, out)
                    ku = theta[p, 5]
                    kp = theta[p, 0] + out[0] * ku * scales[0]
                    ki = theta[p, 1] + out[1] * ku * scales[1]
                    kd = theta[p, 2] + out[2] * ku * scales[2]
                    raw = kp * error + ki * integral[lane] + kd * derivative
                    if not (abs(raw) <= COMMAND_BOUND):
                        diverged[lane] = True
                        continue
                    u = min(max(raw, -u_max), u_max)
                    integral[lane] = integrate(integral[lane], error, raw, u, u_max, ki, dt, back_calculation,
                                               tracking_time)
                    size = abs(true_error)
                    weighted = t * size
                    if k > 0:
                        itae[lane] += 0.5 * dt * (weighted + weighted_previous[lane])
                    weighted_previous[lane] = weighted
                    if k > 0 and k == last_outside[lane] + 1:
                        error_after[lane] = size
                    if size > band:
                        last_outside[lane] = k
                        error_outside[lane] = size
                    if k >= tail_start and true_error != 0.0:
                        sign = 1.0 if true_error > 0.0 else -1.0
                        if sign_previous[lane] != 0.0 and sign != sign_previous[lane]:
                            crossings[lane] += 1
                        sign_previous[lane] = sign
                    peak[lane] = max(peak[lane], direction * (z - final))
                    if record and s == 0:
                        row = traces[p, k]
                        row[0] = t
                        row[1] = measured[k]
                        row[2] = z
                        row[3] = true_error
                        row[4] = derivative
                        row[5] = u
                        row[6] = kp
                        row[7] = ki
                        row[8] = kd
                    if last_sample:
                        continue
                    energy[lane] += u * u * dt
                    travel[lane] += abs(u - held[lane])
                    held[lane] = u
                    if abs(u) >= saturation_level:
                        saturated[lane] += 1
                    soft[lane] += saturation_depth(abs(u), saturation_level, saturation_band)
                    drive = u + drive_extra[k]
                    for i in range(n_states):
                        acc = Bs[i] * drive
                        for j in range(n_states):
                            acc += As[i, j] * x[lane, j]
                        x_next[i] = acc
                    for i in range(n_states):
                        x[lane, i] = x_next[i]
            for lane in range(lanes):
                final_metrics(metrics[first + lane, s], itae[lane], peak[lane], energy[lane], travel[lane],
                              saturated[lane], soft[lane], diverged[lane], last_outside[lane], error_outside[lane],
                              error_after[lane], crossings[lane], band, scale, dt, n_samples, tail_start)
