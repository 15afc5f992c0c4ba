"""Batched closed loop: fuzzy PID on the discrete plant, metrics accumulated on the fly (numba)."""

import numpy as np
from numba import njit

from fpid.fuzzy import infer_scalar

METRICS = ("ITAE", "Ts", "OS", "Eu", "Sr", "diverged")
TRACE_FIELDS = ("t", "r", "z", "e", "ec", "u", "kp", "ki", "kd")
DIVERGENCE_BOUND = 1e6


@njit(cache=True)
def closed_loop(theta, A, B, C, rules, scales, dt, u_max, filter_time, saturation_fraction,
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
    strengths = np.zeros((3, 7))
    corrections = np.zeros(3)
    x = np.zeros(n_states)
    x_next = np.zeros(n_states)
    for p in range(n_particles):
        kp0, ki0, kd0, ke, kec, ku = theta[p]
        x[:] = 0.0
        integral = 0.0
        rate = 0.0
        error_previous = reference[0] - noise[0] if not derivative_kick else 0.0
        itae = 0.0
        energy = 0.0
        saturated = 0
        peak = 0.0
        last_outside = -1
        error_outside = 0.0
        error_after = 0.0
        weighted_previous = 0.0
        diverged = False
        for k in range(n_samples):
            z = 0.0
            for i in range(n_states):
                z += C[i] * x[i]
            if not (abs(z) <= bound):
                diverged = True
                break
            t = k * dt
            true_error = reference[k] - z
            error = true_error - noise[k]
            rate = (filter_time * rate + error - error_previous) / (filter_time + dt)
            error_previous = error
            infer_scalar(ke * error, kec * rate, rules, strengths, corrections)
            kp = kp0 + corrections[0] * ku * scales[0]
            ki = ki0 + corrections[1] * ku * scales[1]
            kd = kd0 + corrections[2] * ku * scales[2]
            raw = kp * error + ki * integral + kd * rate
            u = min(max(raw, -u_max), u_max)
            if not (abs(raw) >= u_max and error * raw > 0.0):
                integral += error * dt
            weighted = t * abs(true_error)
            if k > 0:
                itae += 0.5 * dt * (weighted + weighted_previous)
            weighted_previous = weighted
            if k == last_outside + 1 and k > 0:
                error_after = abs(true_error)
            if abs(true_error) > band:
                last_outside = k
                error_outside = abs(true_error)
            peak = max(peak, direction * (z - final))
            if record:
                row = traces[p, k]
                row[0] = t
                row[1] = reference[k]
                row[2] = z
                row[3] = true_error
                row[4] = rate
                row[5] = u
                row[6] = kp
                row[7] = ki
                row[8] = kd
            if k == n_samples - 1:
                break
            energy += u * u * dt
            if abs(u) >= saturation_level:
                saturated += 1
            drive = u + disturbance[k]
            for i in range(n_states):
                acc = B[i] * drive
                for j in range(n_states):
                    acc += A[i, j] * x[j]
                x_next[i] = acc
            x[:] = x_next
        if diverged or last_outside == n_samples - 1:
            settling = duration
        elif last_outside < 0:
            settling = 0.0
        else:
            settling = (last_outside + (error_outside - band) / (error_outside - error_after)) * dt
        metrics[p, 0] = itae
        metrics[p, 1] = settling
        metrics[p, 2] = max(0.0, peak) / scale
        metrics[p, 3] = energy
        metrics[p, 4] = saturated / (n_samples - 1)
        metrics[p, 5] = 1.0 if diverged else 0.0
