"""The fast closed loop: the reference kernel's arithmetic, 8, 16 or 32 particles in lane-innermost loops (SIMD).

Same metrics as `fpid.model.kernel.closed_loop`, bit for bit: every operation per particle is the reference's,
in the same order, only laid out so that LLVM vectorises across particles. Work arrays live on the stack
(no reference counting, no aliasing with the inputs), the loop body is branch-free (a diverged particle
is frozen by selects), and the fuzzy layer evaluates all seven sets of each output with the four corner
rules of the input cell packed in one integer (one table load per particle and step). The seven sets'
constants are built in, and each set's area and moment terms are written without the operations that are
exact identities for that set (x * 1, x + 0 * w, x - 0 * c): the same values, fewer instructions.
A block of 32 particles is four AVX-512 registers per quantity, four independent chains for the core to
overlap; `fast_metrics` runs wide blocks and narrower ones for the rest, so that a chunk of 15 costs 16.
"""

import numpy as np
from numba import carray, njit, types
from numba.core import cgutils
from numba.extending import intrinsic

from fpid.model.fuzzy import CORNER_BITS
from fpid.model.kernel import COMMAND_BOUND, TAIL_SHARE, command_scale, final_metrics, saturation_depth

BLOCKS = (32, 16, 8)  # particles per block, widest first; 8 doubles are one AVX-512 register
STATES = 4  # plant states, a compile-time constant: a plant of another order uses the reference kernel
OUTPUT_BITS = 4 * CORNER_BITS  # one output's four corner rules in the packed word
SIXTH = 1.0 / 6.0  # m3 of the end sets, as `fpid.model.fuzzy.set_constants` computes it
UNIVERSE = 3.0


@intrinsic
def _stack(typingctx, rows, block, dtype):
    """A pointer to rows x block uninitialised elements of dtype on the stack (both compile-time constants)."""
    if not (isinstance(rows, types.IntegerLiteral) and isinstance(block, types.IntegerLiteral)):
        return None
    size = rows.literal_value * block.literal_value

    def codegen(context, builder, signature, args):
        return cgutils.alloca_once(builder, context.get_value_type(dtype.dtype),
                                   size=context.get_constant(types.intp, size))

    return types.CPointer(dtype.dtype)(rows, block, dtype), codegen


@njit(inline="always")
def _floats(rows, block):
    """A stack array of rows x block float64, row by row."""
    return carray(_stack(rows, block, np.float64), rows * block)


@njit(inline="always")
def _words(rows, block):
    """A stack array of rows x block int32, row by row."""
    return carray(_stack(rows, block, np.int32), rows * block)


@njit(inline="always")
def _integers(rows, block):
    """A stack array of rows x block int64, row by row."""
    return carray(_stack(rows, block, np.int64), rows * block)


def blocks(count: int) -> list[tuple[int, int, int]]:
    """(start, stop, block) runs covering count particles: wide blocks first, the rest padded to a multiple of 8."""
    runs, start = [], 0
    padded = -(-count // BLOCKS[-1]) * BLOCKS[-1]
    for block in BLOCKS:
        size = (padded - start) // block * block
        if size:
            runs.append((start, min(start + size, count), block))
            start += size
    return runs


@njit(inline="always")
def _fired(k, f0, f1, f2, f3, a, b, c, d):
    """Degree of output set k: the largest weight among the corners whose rule concludes k, else 0."""
    k = np.int32(k)
    a = a if f0 == k else 0.0
    b = b if f1 == k else 0.0
    c = c if f2 == k else 0.0
    d = d if f3 == k else 0.0
    return max(max(a, b), max(c, d))


@njit(inline="always")
def _inner_set(peak, w, previous, area, moment):
    """Area and moment after an inner set (peak -2..2 but 0): the reference's terms with c1 = 2, c2 = 1, m3 = 0.

    w (2 - 1 w) is w (2 - w); m2 + 0 w is m2 = -peak; w (-peak) is -(peak w); m1 = 2 peak.
    """
    h = min(min(previous, w), 0.5)
    overlap = h - h * h
    return area + (w * (2.0 - w) - overlap), moment + (w * (2.0 * peak - peak * w) - (peak - 0.5) * overlap)


@njit(cache=True, inline="always")
def integrate_selected(integral, error, raw, u, u_max, ki, dt, back_calculation, tracking_time):
    """`fpid.model.kernel.integrate` without branches: every case computed, the one that applies selected."""
    plain = integral + error * dt
    tracked = plain + (u - raw) * dt / (ki * tracking_time)
    hold = (abs(raw) >= u_max) & (error * raw > 0.0)
    back = tracked if ki != 0.0 else plain
    conditional = integral if hold else plain
    return back if back_calculation else conditional


def compiled_kernel(block: int):
    """fast_closed_loop for blocks of `block` particles, a compile-time constant (each width compiled, cached once)."""

    @njit(cache=True, error_model="numpy")  # no ZeroDivisionError branch: it would stop vectorisation
    def fast_closed_loop(theta, A, B, C, packed, scales, dt, u_max, filter_time, saturation_fraction,
                         settling_band, derivative_kick, back_calculation, tracking_time, command, reference,
                         disturbance, noise, metrics):
        """Metrics (n, S, 9) of theta (n, 6) in S scenarios of a 4-state plant, as closed_loop computes them.

        packed: `fpid.model.fuzzy.pack_corners(rules)`; `block` particles at a time.
        """
        n_particles = theta.shape[0]
        n_scenarios = reference.shape[0]
        n_samples = reference.shape[1]
        saturation_level = saturation_fraction * u_max
        saturation_band = u_max - saturation_level
        tail_start = n_samples - 1 - int(TAIL_SHARE * (n_samples - 1))
        filter_gain = 1.0 / (filter_time + dt)
        mask, corner = np.int32((1 << CORNER_BITS) - 1), np.int32(CORNER_BITS)
        corner_2, corner_3 = np.int32(2 * CORNER_BITS), np.int32(3 * CORNER_BITS)
        output_mask = (1 << OUTPUT_BITS) - 1
        # per-particle parameters, lane by lane
        kp0, ki0, kd0 = _floats(1, block), _floats(1, block), _floats(1, block)
        ke, kec, ku = _floats(1, block), _floats(1, block), _floats(1, block)
        # loop state
        x = _floats(STATES, block)
        integral, rate, error_previous = _floats(1, block), _floats(1, block), _floats(1, block)
        itae, energy, travel = _floats(1, block), _floats(1, block), _floats(1, block)
        held, peak, soft = _floats(1, block), _floats(1, block), _floats(1, block)
        error_outside, error_after = _floats(1, block), _floats(1, block)
        weighted_previous, sign_previous = _floats(1, block), _floats(1, block)
        saturated, last_outside = _integers(1, block), _integers(1, block)
        crossings, diverged = _integers(1, block), _integers(1, block)
        # per-step work
        z, error, true_error = _floats(1, block), _floats(1, block), _floats(1, block)
        derivative, drive = _floats(1, block), _floats(1, block)
        w00, w10, w01, w11 = _floats(1, block), _floats(1, block), _floats(1, block), _floats(1, block)
        code, live = _words(3, block), _integers(1, block)  # code: each output's four corner rules, 32-bit
        area, moment = _floats(3, block), _floats(3, block)  # per output, lane by lane
        for s in range(n_scenarios):
            # the 4 x 4 plant as scalars, summed in the reference's order (acc = B u, then + A[i, j] x[j] for j = 0..3)
            a00, a01, a02, a03 = A[s, 0, 0], A[s, 0, 1], A[s, 0, 2], A[s, 0, 3]
            a10, a11, a12, a13 = A[s, 1, 0], A[s, 1, 1], A[s, 1, 2], A[s, 1, 3]
            a20, a21, a22, a23 = A[s, 2, 0], A[s, 2, 1], A[s, 2, 2], A[s, 2, 3]
            a30, a31, a32, a33 = A[s, 3, 0], A[s, 3, 1], A[s, 3, 2], A[s, 3, 3]
            b0, b1, b2, b3 = B[s, 0], B[s, 1], B[s, 2], B[s, 3]
            h0, h1, h2, h3 = C[s, 0], C[s, 1], C[s, 2], C[s, 3]  # depth z = C x
            target, measured, drive_extra = command[s], reference[s], disturbance[s]
            final, scale, band, direction, bound = command_scale(measured, settling_band)
            for first in range(0, n_particles, block):
                active = min(block, n_particles - first)
                for lane in range(block):
                    p = first + min(lane, active - 1)  # a short last block repeats its last particle
                    kp0[lane], ki0[lane], kd0[lane] = theta[p, 0], theta[p, 1], theta[p, 2]
                    ke[lane], kec[lane], ku[lane] = theta[p, 3], theta[p, 4], theta[p, 5]
                    integral[lane] = 0.0
                    rate[lane] = 0.0
                    error_previous[lane] = -noise[0]
                    itae[lane] = 0.0
                    energy[lane] = 0.0
                    travel[lane] = 0.0
                    held[lane] = 0.0
                    peak[lane] = 0.0
                    soft[lane] = 0.0
                    error_outside[lane] = 0.0
                    error_after[lane] = 0.0
                    weighted_previous[lane] = 0.0
                    sign_previous[lane] = 0.0
                    saturated[lane] = 0
                    last_outside[lane] = -1
                    crossings[lane] = 0
                    diverged[lane] = 0
                for i in range(STATES * block):
                    x[i] = 0.0
                target_previous = 0.0
                for k in range(n_samples):
                    t = k * dt
                    running = k != n_samples - 1
                    jump = 0.0 if derivative_kick else target[k] - target_previous
                    target_previous = target[k]
                    r, m, noise_k = target[k], measured[k], noise[k]
                    for lane in range(block):
                        z[lane] = 0.0 + h0 * x[lane] + h1 * x[block + lane] + h2 * x[2 * block + lane] \
                            + h3 * x[3 * block + lane]
                    for lane in range(block):
                        ok = (diverged[lane] == 0) & (abs(z[lane]) <= bound)
                        live[lane] = 1 if ok else 0
                        zl = z[lane] if ok else 0.0  # a frozen particle's inputs stay finite
                        true_error[lane] = m - zl
                        e = r - zl - noise_k
                        before = error_previous[lane] + jump if jump != 0.0 else error_previous[lane]
                        d = (filter_time * rate[lane] + e - before) * filter_gain
                        error[lane] = e
                        derivative[lane] = d
                        fuzzy_e = min(max(ke[lane] * e, -UNIVERSE), UNIVERSE) + UNIVERSE
                        fuzzy_ec = min(max(kec[lane] * d, -UNIVERSE), UNIVERSE) + UNIVERSE
                        fuzzy_e = fuzzy_e if ok else UNIVERSE
                        fuzzy_ec = fuzzy_ec if ok else UNIVERSE
                        i_e = min(int(fuzzy_e), 5)
                        i_ec = min(int(fuzzy_ec), 5)
                        fe = fuzzy_e - i_e
                        fc = fuzzy_ec - i_ec
                        w00[lane] = min(1.0 - fe, 1.0 - fc)
                        w10[lane] = min(fe, 1.0 - fc)
                        w01[lane] = min(1.0 - fe, fc)
                        w11[lane] = min(fe, fc)
                        word = packed[i_e * 6 + i_ec]
                        code[lane] = np.int32(word & output_mask)
                        code[block + lane] = np.int32((word >> OUTPUT_BITS) & output_mask)
                        code[2 * block + lane] = np.int32(word >> (2 * OUTPUT_BITS))
                    for o in range(3):
                        for lane in range(block):  # 32-bit fields: half the register width of int64
                            word = code[o * block + lane]
                            f0, f1 = word & mask, (word >> corner) & mask
                            f2, f3 = (word >> corner_2) & mask, word >> corner_3
                            a, b, c, d = w00[lane], w10[lane], w01[lane], w11[lane]
                            v0, v1 = _fired(0, f0, f1, f2, f3, a, b, c, d), _fired(1, f0, f1, f2, f3, a, b, c, d)
                            v2, v3 = _fired(2, f0, f1, f2, f3, a, b, c, d), _fired(3, f0, f1, f2, f3, a, b, c, d)
                            v4, v5 = _fired(4, f0, f1, f2, f3, a, b, c, d), _fired(5, f0, f1, f2, f3, a, b, c, d)
                            v6 = _fired(6, f0, f1, f2, f3, a, b, c, d)
                            # set 0, the left half triangle: nothing before it overlaps, so its overlap term is 0
                            total = v0 * (1.0 - 0.5 * v0)
                            turning = 0.0 + v0 * (-2.5 + v0 * (1.0 + SIXTH * v0))
                            total, turning = _inner_set(-2.0, v1, v0, total, turning)
                            total, turning = _inner_set(-1.0, v2, v1, total, turning)
                            # set 3, peak 0: m1 = 0 and m2 + 0 w = +0, so its moment term is 0 + 0.5 overlap
                            h = min(min(v2, v3), 0.5)
                            overlap = h - h * h
                            total += v3 * (2.0 - v3) - overlap
                            turning += 0.5 * overlap
                            total, turning = _inner_set(1.0, v4, v3, total, turning)
                            total, turning = _inner_set(2.0, v5, v4, total, turning)
                            # set 6, the right half triangle
                            h = min(min(v5, v6), 0.5)
                            overlap = h - h * h
                            total += v6 * (1.0 - 0.5 * v6) - overlap
                            turning += v6 * (2.5 + v6 * (-1.0 - SIXTH * v6)) - 2.5 * overlap
                            area[o * block + lane] = total
                            moment[o * block + lane] = turning
                    for lane in range(block):
                        e = error[lane]
                        d = derivative[lane]
                        gain = ku[lane]
                        # the centroids divided here, where LLVM vectorises the division
                        kp = kp0[lane] + moment[lane] / area[lane] * gain * scales[0]
                        ki = ki0[lane] + moment[block + lane] / area[block + lane] * gain * scales[1]
                        kd = kd0[lane] + moment[2 * block + lane] / area[2 * block + lane] * gain * scales[2]
                        raw = kp * e + ki * integral[lane] + kd * d
                        alive = (live[lane] == 1) & (abs(raw) <= COMMAND_BOUND)
                        diverged[lane] = diverged[lane] if alive else 1
                        raw = raw if alive else 0.0
                        u = min(max(raw, -u_max), u_max)
                        updated = integrate_selected(integral[lane], e, raw, u, u_max, ki, dt, back_calculation,
                                                     tracking_time)
                        integral[lane] = updated if alive else integral[lane]
                        rate[lane] = d if alive else rate[lane]
                        error_previous[lane] = e if alive else error_previous[lane]
                        size = abs(true_error[lane])
                        weighted = t * size
                        summed = itae[lane] + 0.5 * dt * (weighted + weighted_previous[lane])
                        itae[lane] = summed if alive & (k > 0) else itae[lane]
                        weighted_previous[lane] = weighted if alive else weighted_previous[lane]
                        after = alive & (k > 0) & (k == last_outside[lane] + 1)
                        error_after[lane] = size if after else error_after[lane]
                        outside = alive & (size > band)
                        last_outside[lane] = k if outside else last_outside[lane]
                        error_outside[lane] = size if outside else error_outside[lane]
                        tail = alive & (k >= tail_start) & (true_error[lane] != 0.0)
                        sign = 1.0 if true_error[lane] > 0.0 else -1.0
                        flipped = tail & (sign_previous[lane] != 0.0) & (sign != sign_previous[lane])
                        crossings[lane] += 1 if flipped else 0
                        sign_previous[lane] = sign if tail else sign_previous[lane]
                        highest = max(peak[lane], direction * (z[lane] - final))
                        peak[lane] = highest if alive else peak[lane]
                        moving = alive & running
                        energy[lane] = energy[lane] + u * u * dt if moving else energy[lane]
                        travel[lane] = travel[lane] + abs(u - held[lane]) if moving else travel[lane]
                        held[lane] = u if moving else held[lane]
                        saturated[lane] += 1 if moving & (abs(u) >= saturation_level) else 0
                        depth = saturation_depth(abs(u), saturation_level, saturation_band)
                        soft[lane] = soft[lane] + depth if moving else soft[lane]
                        drive[lane] = u + drive_extra[k]
                        live[lane] = 1 if moving else 0
                    for lane in range(block):
                        x0, x1, x2, x3 = x[lane], x[block + lane], x[2 * block + lane], x[3 * block + lane]
                        v = drive[lane]
                        n0 = b0 * v + a00 * x0 + a01 * x1 + a02 * x2 + a03 * x3
                        n1 = b1 * v + a10 * x0 + a11 * x1 + a12 * x2 + a13 * x3
                        n2 = b2 * v + a20 * x0 + a21 * x1 + a22 * x2 + a23 * x3
                        n3 = b3 * v + a30 * x0 + a31 * x1 + a32 * x2 + a33 * x3
                        keep = live[lane] == 1
                        x[lane] = n0 if keep else x0
                        x[block + lane] = n1 if keep else x1
                        x[2 * block + lane] = n2 if keep else x2
                        x[3 * block + lane] = n3 if keep else x3
                for lane in range(active):
                    final_metrics(metrics[first + lane, s], itae[lane], peak[lane], energy[lane], travel[lane],
                                  saturated[lane], soft[lane], diverged[lane] == 1, last_outside[lane],
                                  error_outside[lane], error_after[lane], crossings[lane], band, scale, dt, n_samples,
                                  tail_start)


    return fast_closed_loop


KERNELS = {block: compiled_kernel(block) for block in BLOCKS}


def fast_metrics(theta, A, B, C, packed, *settings, metrics) -> None:
    """The kernel over theta (n, 6) into metrics (n, S, 9), in the runs of `blocks(n)`.

    settings: fast_closed_loop's arguments from scales to noise, in its order (a KernelSettings, then the signals).
    """
    theta = np.ascontiguousarray(theta)
    for start, stop, block in blocks(theta.shape[0]):
        KERNELS[block](theta[start:stop], A, B, C, packed, *settings, metrics[start:stop])
