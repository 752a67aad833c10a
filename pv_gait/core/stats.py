"""Small statistics helpers for reporting runs across seeds."""

from __future__ import annotations

import math

import numpy as np

_Z975 = 1.959963984540054


def t_quantile_975(dof: int) -> float:
    """Two-sided 95% Student t quantile t_{0.975, dof}.

    Tabulated for dof <= 10; above, the Cornish-Fisher expansion of t around
    the normal quantile (Abramowitz and Stegun 26.7.5), within 1e-4 there.
    """
    if dof < 1:
        raise ValueError("need at least 2 samples for a confidence interval")
    exact = {1: 12.706205, 2: 4.302653, 3: 3.182446, 4: 2.776445, 5: 2.570582,
             6: 2.446912, 7: 2.364624, 8: 2.306004, 9: 2.262157, 10: 2.228139}
    if dof in exact:
        return exact[dof]
    z, n = _Z975, float(dof)
    return (z + (z**3 + z) / (4 * n) + (5 * z**5 + 16 * z**3 + 3 * z) / (96 * n**2)
            + (3 * z**7 + 19 * z**5 + 17 * z**3 - 15 * z) / (384 * n**3)
            + (79 * z**9 + 776 * z**7 + 1482 * z**5 - 1920 * z**3 - 945 * z) / (92160 * n**4))


def mean_ci95(samples: np.ndarray, axis: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """Mean and half-width of the 95% t confidence interval along ``axis``."""
    x = np.asarray(samples, dtype=float)
    n = x.shape[axis]
    mean = x.mean(axis=axis)
    if n < 2:
        return mean, np.full_like(mean, math.nan)
    half = t_quantile_975(n - 1) * x.std(axis=axis, ddof=1) / math.sqrt(n)
    return mean, half


def first_crossing(curve: np.ndarray, threshold: float, window: int) -> "int | None":
    """First step (1-based count of steps) at which the moving average of ``curve``
    over ``window`` consecutive entries reaches ``threshold``, or None."""
    x = np.asarray(curve, dtype=float)
    if window < 1 or x.size < window:
        return None
    sums = np.convolve(x, np.ones(window), mode="valid") / window
    hits = np.flatnonzero(sums >= threshold)
    return int(hits[0] + window) if hits.size else None
