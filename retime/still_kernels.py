"""numba kernels of a noiseless turn's still samples (:func:`retime.follow.still_tolerance`, ``_still_middle``)
and the runs and noise they read, for :mod:`retime.follow_kernels`; the same arithmetic as the numpy functions
of :mod:`retime.follow`, so the two paths agree bit for bit."""

from __future__ import annotations

import math

import numpy as np

from retime.jit import njit_cached


@njit_cached
def still_tolerance(top, quiet, level):  # pragma: no cover - compiled
    # retime.follow.still_tolerance
    s = np.sort(top)[::-1]
    n = s.shape[0]
    distinct, end, stepped = 1, s[n - 1], False
    for i in range(1, n):
        gap = s[i - 1] - s[i]
        if gap > 1e-9:
            distinct += 1
        if gap > 0.5 * level and not stepped:
            end, stepped = s[i - 1], True
    if distinct > 0.5 * n:
        return quiet
    return (s[0] - end) + quiet


@njit_cached
def run_above(g, j, lev):  # pragma: no cover - compiled
    left = 0
    for i in range(j - 1, -1, -1):
        if not g[i] >= lev:
            left = i + 1
            break
    n = g.shape[0]
    right = n - 1
    for i in range(j + 1, n):
        if not g[i] >= lev:
            right = i - 1
            break
    return left, right


@njit_cached
def top_depth(g, j, count):  # pragma: no cover - compiled
    # retime.follow.top_depth
    left, right, n = j, j, g.shape[0]
    while right - left + 1 < count and (left > 0 or right < n - 1):
        if right == n - 1 or (left > 0 and g[left - 1] >= g[right + 1]):
            left -= 1
        else:
            right += 1
    low = g[left]
    for i in range(left + 1, right + 1):
        if g[i] < low:
            low = g[i]
    return g[j] - low


@njit_cached
def run_edges(tt, g, left, right, lev):  # pragma: no cover - compiled
    if left == 0:
        t0 = tt[left]
    else:
        t0 = tt[left - 1] + (lev - g[left - 1]) / (g[left] - g[left - 1]) * (tt[left] - tt[left - 1])
    if right == g.shape[0] - 1:
        t1 = tt[right]
    else:
        t1 = tt[right] + (g[right] - lev) / (g[right] - g[right + 1]) * (tt[right + 1] - tt[right])
    return t0, t1


@njit_cached
def median(d):  # pragma: no cover - compiled
    s = np.sort(d)
    n = s.shape[0]
    if n % 2 == 1:
        return (0.0 + s[n // 2]) / 1.0
    return ((0.0 + s[n // 2 - 1]) + s[n // 2]) / 2.0


@njit_cached
def quiet_level(g, level, size):  # pragma: no cover - compiled
    # retime.follow._quiet_level (third differences); -1.0 for None
    n = g.shape[0]
    if n < 7:
        return -1.0
    d = np.empty(n - 3)
    for i in range(n - 3):
        d1a = g[i + 1] - g[i]
        d1b = g[i + 2] - g[i + 1]
        d1c = g[i + 3] - g[i + 2]
        d2a = d1b - d1a
        d2b = d1c - d1b
        d[i] = abs(d2b - d2a)
    noise = 4.0 * median(d) / (0.6745 * math.sqrt(20.0))
    eps = 1e-12 * size if 1e-12 * size > noise else noise  # (Python's max)
    return eps if eps < 0.1 * level else -1.0


@njit_cached
def still_middle(tt, g, jm, top, quiet, merge):  # pragma: no cover - compiled
    # retime.follow._still_middle; NaN for None
    still = still_tolerance(top, quiet, merge)
    l2, r2 = run_above(g, jm, g[jm] - still)
    if r2 - l2 >= 6 and l2 > 0 and r2 < g.shape[0] - 1:
        e0, e1 = run_edges(tt, g, l2, r2, g[jm] - still)
        return 0.5 * (e0 + e1)
    return np.nan
