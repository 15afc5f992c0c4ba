"""Depth plant: rudder angle to depth transfer function, deviations, exact ZOH discretisation."""

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class DiscretePlant:
    """x[k+1] = A x[k] + B u[k], z[k] = C x[k]; strictly proper, sampled at dt (s)."""

    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    dt: float


def check_transfer_function(num, den, key: str = "plant") -> tuple[np.ndarray, np.ndarray]:
    """Validated (num, den) coefficient arrays, highest power first; ValueError naming the key."""
    try:
        num = np.atleast_1d(np.asarray(num, dtype=float))
        den = np.atleast_1d(np.asarray(den, dtype=float))
    except (TypeError, ValueError):
        raise ValueError(f"{key}.num/{key}.den: expected lists of numbers") from None
    if num.ndim != 1 or num.size == 0 or not np.all(np.isfinite(num)):
        raise ValueError(f"{key}.num: expected a non-empty list of finite coefficients, got {num.tolist()}")
    if den.ndim != 1 or den.size == 0 or not np.all(np.isfinite(den)):
        raise ValueError(f"{key}.den: expected a non-empty list of finite coefficients, got {den.tolist()}")
    den = np.trim_zeros(den, "f")
    num = np.trim_zeros(num, "f")
    if den.size == 0:
        raise ValueError(f"{key}.den: the denominator is zero")
    if num.size == 0:
        raise ValueError(f"{key}.num: the numerator is zero")
    if num.size >= den.size:
        raise ValueError(
            f"{key}.num: order {num.size - 1} must be below the denominator's order {den.size - 1} (strictly proper)"
        )
    return num, den


def deviation_names(den) -> list[str]:
    """Deviations that change the plant: gain, and den_sK for each non-zero s^K coefficient below the leading one."""
    den = np.asarray(den, dtype=float)
    order = den.size - 1
    return ["gain"] + [f"den_s{power}" for power in range(order - 1, -1, -1) if den[order - power] != 0.0]


def deviate(num, den, deviation: dict | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Scale the numerator by 1+gain and each den_sK coefficient by 1+den_sK (fractions)."""
    num = np.array(num, dtype=float)
    den = np.array(den, dtype=float)
    order = den.size - 1
    known = deviation_names(den)
    for name, value in (deviation or {}).items():
        value = float(value)
        if not np.isfinite(value) or value <= -1.0:
            raise ValueError(f"plant.deviation.{name}: expected a finite fraction > -1, got {value}")
        if name not in known:
            raise ValueError(f"plant.deviation.{name}: unknown or without effect; expected one of {', '.join(known)} "
                             "(gain and the plant's non-zero denominator coefficients)")
        if name == "gain":
            num = num * (1.0 + value)
        else:
            den[order - int(name[5:])] *= 1.0 + value
    return num, den


def state_space(num, den) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Controller canonical form (A, B, C) of a strictly proper num/den, as scipy.signal.tf2ss builds it."""
    num, den = check_transfer_function(num, den)
    num, den = num / den[0], den / den[0]
    order = den.size - 1
    padded = np.concatenate([np.zeros(order + 1 - num.size), num])
    A = np.vstack([-den[None, 1:], np.eye(order - 1, order)])
    B = np.eye(order, 1)
    C = padded[None, 1:] - np.outer(padded[:1], den[1:])
    return A, B, C


def discretise(num, den, dt: float) -> DiscretePlant:
    """Exact zero-order-hold discretisation of num/den at step dt (s): expm of the augmented matrix."""
    from scipy.linalg import expm  # a third of scipy.signal's import time

    A, B, C = state_space(num, den)
    order = A.shape[0]
    augmented = np.vstack([np.hstack([A, B]), np.zeros((1, order + 1))])
    exponential = expm(dt * augmented)[:order, :]
    Ad, Bd = exponential[:, :order], exponential[:, order:]
    return DiscretePlant(np.ascontiguousarray(Ad), np.ascontiguousarray(Bd[:, 0]), np.ascontiguousarray(C[0]), dt)
