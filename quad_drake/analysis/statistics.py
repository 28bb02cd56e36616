"""Statistics the analyses share: a binomial rate's interval, a paired test, a line fit."""

import math

import numpy as np


def wilson_interval(successes: int, trials: int, z: float = 1.96) -> list[float]:
    """[low, high]: the Wilson score interval of a binomial rate (95 % for z = 1.96). It
    stays inside [0, 1] and is not empty at 0/n or n/n, unlike the normal approximation."""
    if trials <= 0:
        return [0.0, 1.0]
    rate = successes / trials
    scale = 1.0 + z * z / trials
    centre = (rate + z * z / (2 * trials)) / scale
    half = z * math.sqrt(rate * (1.0 - rate) / trials + z * z / (4 * trials * trials)) / scale
    return [max(0.0, centre - half), min(1.0, centre + half)]


def mcnemar_exact(only_a: int, only_b: int) -> float:
    """Two-sided exact McNemar p-value: P(a split at least as uneven as only_a : only_b)
    of only_a + only_b fair coin flips (1 when there is no discordant trial)."""
    n = only_a + only_b
    if n == 0:
        return 1.0
    tail = sum(math.comb(n, k) for k in range(min(only_a, only_b) + 1)) / 2.0**n
    return min(1.0, 2.0 * tail)


def fit_line(x, y) -> tuple[float, float, float]:
    """Least-squares y = slope * x + intercept; returns (slope, intercept, r_squared).

    r_squared = 1 - SS_res / SS_tot (nan when y is constant and the fit is not exact, 1.0
    when it is). Raises ValueError for fewer than two distinct x or non-finite data."""
    x = np.asarray(x, dtype=float).ravel()
    y = np.asarray(y, dtype=float).ravel()
    if x.shape != y.shape:
        raise ValueError(f"x and y differ in length ({x.size} vs {y.size})")
    if not (np.all(np.isfinite(x)) and np.all(np.isfinite(y))):
        raise ValueError("x and y must be finite")
    if np.unique(x).size < 2:
        raise ValueError("a line needs at least two distinct x values")
    design = np.stack([x, np.ones_like(x)], axis=1)
    (slope, intercept), *_ = np.linalg.lstsq(design, y, rcond=None)
    residual = y - (slope * x + intercept)
    ss_res = float(residual @ residual)
    ss_tot = float(((y - y.mean()) ** 2).sum())
    if ss_tot > 0.0:
        r_squared = 1.0 - ss_res / ss_tot
    else:
        r_squared = 1.0 if ss_res <= 1e-30 else math.nan
    return float(slope), float(intercept), float(r_squared)
