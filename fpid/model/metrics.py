"""Reference definitions of the five metrics on sampled traces (the kernel streams the same ones)."""

import numpy as np


def itae(t: np.ndarray, error: np.ndarray) -> float:
    """Integral of t |e| dt (m s^2), trapezoidal over the samples."""
    weighted = t * np.abs(error)
    return float(np.sum(0.5 * np.diff(t) * (weighted[1:] + weighted[:-1])))


def settling_time(t: np.ndarray, error: np.ndarray, final: float, band: float = 0.02) -> float:
    """First time (s) after which |e| stays within band*|final|, interpolated between samples."""
    limit = band * abs(final)
    outside = np.flatnonzero(np.abs(error) > limit)
    if outside.size == 0:
        return float(t[0])
    last = outside[-1]
    if last == t.size - 1:
        return float(t[-1])
    before, after = abs(error[last]), abs(error[last + 1])
    return float(t[last] + (t[last + 1] - t[last]) * (before - limit) / (before - after))


def overshoot(depth: np.ndarray, final: float) -> float:
    """Relative overshoot max(0, (max z - r) / r) towards the final command's sign."""
    direction = 1.0 if final >= 0 else -1.0
    return float(max(0.0, np.max(direction * (depth - final))) / abs(final))


def control_energy(t: np.ndarray, command: np.ndarray) -> float:
    """Integral of u^2 dt with u held over [t_k, t_k+1) (rudder units^2 s)."""
    return float(np.sum(command[:-1] ** 2 * np.diff(t)))


def total_variation(command: np.ndarray) -> float:
    """Rudder travel sum |u_k - u_k-1| over the held samples, from rest (u = 0 before t = 0), rudder units."""
    held = np.concatenate([[0.0], command[:-1]])
    return float(np.sum(np.abs(np.diff(held))))


def saturation_rate(command: np.ndarray, u_max: float, fraction: float = 0.95) -> float:
    """Fraction of held samples with |u| >= fraction * u_max."""
    return float(np.mean(np.abs(command[:-1]) >= fraction * u_max))


def stable(error: np.ndarray, band: float, tail_share: float = 0.2, crossings: int = 2) -> bool:
    """Inside the band at the end, and not leaving it in the last tail_share with >= crossings sign changes of e."""
    size = np.abs(error)
    if size[-1] > band:
        return False
    tail = error[error.size - 1 - int(tail_share * (error.size - 1)):]
    signs = np.sign(tail[tail != 0.0])
    changes = int(np.count_nonzero(signs[1:] != signs[:-1]))
    return not (np.any(np.abs(tail) > band) and changes >= crossings)
