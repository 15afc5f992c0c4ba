"""Batched closed loop: fuzzy PID on the discrete plant, metrics accumulated on the fly (numba)."""

import numpy as np
from numba import njit

from fpid.fuzzy import infer_scalar

METRICS = ("ITAE", "Ts", "OS", "Eu", "Sr", "diverged", "TV")  # TV: rudder travel, sum |u_k - u_k-1|
TRACE_FIELDS = ("t", "r", "z", "e", "ec", "u", "kp", "ki", "kd")
DIVERGENCE_BOUND = 1e6
COMMAND_BOUND = 1e300  # an unsaturated command beyond this (or NaN) counts as divergence
LANES = 8  # particles stepped together, so their independent dependency chains overlap in the CPU


@njit(cache=True)
def closed_loop(theta, A, B, C, table, scales, dt, u_max, filter_time, saturation_fraction,
                settling_band, derivative_kick, reference, disturbance, noise, metrics, traces):
    """Simulate theta (n, 6) over len(reference) samples; metrics (n, 6) out, traces (n|0, N+1, 9) out."""
    n_particles = theta.shape[0]
    n_samples = reference.shape[0]
    n_states = A.shape[0]
    record = traces.shape[0] == n_particles
    final = reference[n_samples - 1]
    scale = abs(final) if final != 0.0 else 1.0
    band = settling_band * scale
    direction = 1.0 if final >= 0.0 else -1.0
    bound = DIVERGENCE_BOUND * max(1.0, scale)
    saturation_level = saturation_fraction * u_max
    duration = (n_samples - 1) * dt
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
    command = np.zeros(LANES)  # the last held command; 0 at rest before t = 0
    saturated = np.zeros(LANES, dtype=np.int64)
    peak = np.zeros(LANES)
    last_outside = np.zeros(LANES, dtype=np.int64)
    error_outside = np.zeros(LANES)
    error_after = np.zeros(LANES)
    weighted_previous = np.zeros(LANES)
    diverged = np.zeros(LANES, dtype=np.bool_)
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
            command[lane] = 0.0
            saturated[lane] = 0
            peak[lane] = 0.0
            last_outside[lane] = -1
            error_outside[lane] = 0.0
            error_after[lane] = 0.0
            weighted_previous[lane] = 0.0
            diverged[lane] = False
        command_previous = 0.0
        for k in range(n_samples):
            t = k * dt
            last_sample = k == n_samples - 1
            jump = 0.0 if derivative_kick else reference[k] - command_previous  # kept out of de/dt
            command_previous = reference[k]
            for lane in range(lanes):
                if diverged[lane]:
                    continue
                p = first + lane
                z = 0.0
                for i in range(n_states):
                    z += C[i] * x[lane, i]
                if not (abs(z) <= bound):
                    diverged[lane] = True
                    continue
                true_error = reference[k] - z
                error = true_error - noise[k]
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
                if not (abs(raw) >= u_max and error * raw > 0.0):
                    integral[lane] += error * dt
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
                peak[lane] = max(peak[lane], direction * (z - final))
                if record:
                    row = traces[p, k]
                    row[0] = t
                    row[1] = reference[k]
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
                travel[lane] += abs(u - command[lane])
                command[lane] = u
                if abs(u) >= saturation_level:
                    saturated[lane] += 1
                drive = u + disturbance[k]
                for i in range(n_states):
                    acc = B[i] * drive
                    for j in range(n_states):
                        acc += A[i, j] * x[lane, j]
                    x_next[i] = acc
                for i in range(n_states):
                    x[lane, i] = x_next[i]
        for lane in range(lanes):
            p = first + lane
            if diverged[lane] or last_outside[lane] == n_samples - 1:
                settling = duration
            elif last_outside[lane] < 0:
                settling = 0.0
            else:
                excess = error_outside[lane] - band
                settling = (last_outside[lane] + excess / (error_outside[lane] - error_after[lane])) * dt
            metrics[p, 0] = itae[lane]
            metrics[p, 1] = settling
            metrics[p, 2] = max(0.0, peak[lane]) / scale
            metrics[p, 3] = energy[lane]
            metrics[p, 4] = saturated[lane] / (n_samples - 1)
            metrics[p, 5] = 1.0 if diverged[lane] else 0.0
            metrics[p, 6] = travel[lane]
