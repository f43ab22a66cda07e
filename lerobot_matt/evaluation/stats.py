"""Episode-level statistics: mean, sample std and a Student-t 95 % confidence interval (numpy only)."""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from functools import lru_cache

import numpy as np


def _t_cdf_upper_half(x: float, df: int) -> float:
    """P(0 <= T <= x) for Student's t with ``df`` degrees of freedom (Simpson's rule on the density)."""
    if x <= 0.0:
        return 0.0
    log_c = math.lgamma((df + 1) / 2) - math.lgamma(df / 2) - 0.5 * math.log(df * math.pi)
    # Substitute u = atan(t) so the heavy tail of small df maps to a finite, smooth integrand.
    n = 4096
    u = np.linspace(0.0, math.atan(x), n + 1)
    t = np.tan(u)
    f = np.exp(log_c - (df + 1) / 2 * np.log1p(t * t / df)) / np.cos(u) ** 2
    w = np.ones(n + 1)
    w[1:-1:2] = 4.0
    w[2:-1:2] = 2.0
    return float((u[1] - u[0]) / 3.0 * np.dot(w, f))


@lru_cache(maxsize=256)
def t_quantile(p: float, df: int) -> float:
    """The ``p`` quantile (0.5 < p < 1) of Student's t with ``df`` >= 1 degrees of freedom."""
    if not 0.5 < p < 1.0:
        raise ValueError(f"p must be in (0.5, 1), got {p!r}")
    if isinstance(df, bool) or not isinstance(df, int) or df < 1:
        raise ValueError(f"df must be an int >= 1, got {df!r}")
    target = p - 0.5
    lo, hi = 0.0, 1.0
    while _t_cdf_upper_half(hi, df) < target:
        hi *= 2.0
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        if _t_cdf_upper_half(mid, df) < target:
            lo = mid
        else:
            hi = mid
    return 0.5 * (lo + hi)


@dataclass(frozen=True)
class EpisodeStat:
    """mean ± sample std (ddof 1) over ``n`` finite episode values and the 95 % t interval of the mean."""

    mean: float
    std: float
    ci_low: float
    ci_high: float
    n: int


def episode_stat(values: Sequence[float] | np.ndarray, confidence: float = 0.95) -> EpisodeStat:
    """Summarise per-episode values; NaN entries (e.g. never detected) are left out and not counted."""
    if not 0.0 < confidence < 1.0:
        raise ValueError(f"confidence must be in (0, 1), got {confidence!r}")
    arr = np.asarray(values, dtype=np.float64).ravel()
    arr = arr[np.isfinite(arr)]
    n = int(arr.size)
    if n == 0:
        return EpisodeStat(math.nan, math.nan, math.nan, math.nan, 0)
    mean = float(arr.mean())
    if n == 1:
        return EpisodeStat(mean, math.nan, math.nan, math.nan, 1)
    std = float(arr.std(ddof=1))
    half = t_quantile(0.5 + confidence / 2.0, n - 1) * std / math.sqrt(n)
    return EpisodeStat(mean, std, mean - half, mean + half, n)


@dataclass(frozen=True)
class PooledInterval:
    """The 95 % interval of a mean pooled over the items (targets) of ``n_groups`` groups (episodes)."""

    ci_low: float
    ci_high: float
    n_groups: int


def pooled_interval(
    groups: Sequence[Sequence[float] | np.ndarray], confidence: float = 0.95
) -> PooledInterval:
    """Interval of ``mean(concatenate(groups))`` with the groups, not the items, as independent draws.

    The targets of one episode share its spawn, map region and trajectory, so they are not independent:
    a per-target interval would be far too narrow. The pooled mean is the ratio sum(S_g) / sum(n_g) of
    the groups' sums and counts; its variance is the cluster-robust (linearised) ratio variance
    G / (G - 1) * sum((S_g - R n_g)^2) / (sum n_g)^2, with a Student-t quantile on G - 1 degrees of
    freedom. Non-finite items are left out; a group without items counts as a group of size 0.
    """
    if not 0.0 < confidence < 1.0:
        raise ValueError(f"confidence must be in (0, 1), got {confidence!r}")
    sums, counts = [], []
    for group in groups:
        arr = np.asarray(group, dtype=np.float64).ravel()
        arr = arr[np.isfinite(arr)]
        sums.append(float(arr.sum()))
        counts.append(arr.size)
    s, c = np.asarray(sums), np.asarray(counts, dtype=np.float64)
    g = int(s.size)
    if g < 2 or c.sum() == 0:
        return PooledInterval(math.nan, math.nan, g)
    ratio = float(s.sum() / c.sum())
    var = g / (g - 1) * float(np.sum((s - ratio * c) ** 2)) / float(c.sum()) ** 2
    half = t_quantile(0.5 + confidence / 2.0, g - 1) * math.sqrt(var)
    return PooledInterval(ratio - half, ratio + half, g)
