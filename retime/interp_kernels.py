"""numba kernels of ``np.interp``'s search and formula (the numpy path and its description: :mod:`retime.interp`).

Module-level so that numba's on-disk cache holds them, and so that other
kernels (:mod:`retime.features_kernels`, :mod:`retime.follow_kernels`)
call the one search instead of writing it out again; imported only when
numba is available (:func:`retime.jit.compiled`).
"""

from __future__ import annotations

import numpy as np

from retime.jit import njit_cached


@njit_cached
def first_above(xp, x, lo, hi):  # pragma: no cover - compiled
    # the first index in [lo, hi) of xp (non-decreasing) whose sample is above x, hi if none (bisection; a NaN
    # x is above everything, as numpy's searchsorted(side="right") has it)
    while lo < hi:
        mid = lo + ((hi - lo) >> 1)
        if x < xp[mid]:
            hi = mid
        else:
            lo = mid + 1
    return lo


@njit_cached
def last_at_or_below(xp, x, j):  # pragma: no cover - compiled
    # the last sample of xp (increasing, at least two, xp[0] <= x <= xp[-1]) at or below x: a few steps on
    # from the guess j (queries mostly come in order), else bisection over what is left
    m = xp.shape[0]
    if j > m - 1:
        j = m - 1
    if xp[j] <= x:
        steps = 0
        while j + 1 < m and xp[j + 1] <= x and steps < 8:
            j += 1
            steps += 1
        if j + 1 < m and xp[j + 1] <= x:
            j = first_above(xp, x, j + 1, m) - 1
    else:
        j = first_above(xp, x, 0, j) - 1
    return j


@njit_cached
def interp_cols(q, xp, F):  # pragma: no cover - compiled
    # numpy's arr_interp for each row of F at the points q, one search per point
    k = q.shape[0]
    m = xp.shape[0]
    d = F.shape[0]
    out = np.empty((k, d))
    j = 0
    for i in range(k):
        x = q[i]
        if m == 1:  # (numpy: the one value, whatever x, NaN too)
            for c in range(d):
                out[i, c] = F[c, 0]
            continue
        if x != x:
            for c in range(d):
                out[i, c] = x
            continue
        if x > xp[m - 1]:
            for c in range(d):
                out[i, c] = F[c, m - 1]
            continue
        if x < xp[0]:
            for c in range(d):
                out[i, c] = F[c, 0]
            continue
        j = last_at_or_below(xp, x, j)
        if j == m - 1 or xp[j] == x:
            for c in range(d):
                out[i, c] = F[c, j]
            continue
        dx = xp[j + 1] - xp[j]
        for c in range(d):
            slope = (F[c, j + 1] - F[c, j]) / dx
            r = slope * (x - xp[j]) + F[c, j]
            if r != r:
                r = slope * (x - xp[j + 1]) + F[c, j + 1]
                if r != r and F[c, j] == F[c, j + 1]:
                    r = F[c, j]
            out[i, c] = r
    return out
