"""``np.interp`` of several columns at the same query points, one search per point.

A retiming interpolates along a path again and again: both screen
coordinates (and sometimes the original arc) at the same arc positions.
``np.interp`` searches for every query point once per column; the compiled
kernel here searches once (a walk from the previous point's interval,
since queries mostly come in order) and applies numpy's formula to every
column: ``slope * (x - xp[j]) + fp[j]`` with ``slope = (fp[j+1] - fp[j]) /
(xp[j+1] - xp[j])``, ``fp[j]`` where ``x`` is a sample or the last one,
the end values outside, NaN for a NaN ``x``, and numpy's fallbacks where the
slope is not finite.  So the values are ``np.interp``'s bit for bit
(``tests/test_interp.py``).  Without numba, numpy runs column by column.
"""

from __future__ import annotations

import numpy as np

from retime.jit import compiled, njit_cached


def interp_columns(q: np.ndarray, xp: np.ndarray, cols: list[np.ndarray] | tuple[np.ndarray, ...]) -> np.ndarray:
    """``np.column_stack([np.interp(q, xp, c) for c in cols])``.

    Parameters
    ----------
    q : ndarray, shape (k,)
        Query points.
    xp : ndarray, shape (m,)
        Sample points, increasing (as ``np.interp`` needs them).
    cols : sequence of ndarray, each shape (m,)
        Values at ``xp``.

    Returns
    -------
    ndarray, shape (k, len(cols)), float64
    """
    qa = np.asarray(q)
    xa = np.asarray(xp)
    kern = compiled(_build_interp_kernel) if qa.size >= 16 else None  # (a few points: numpy's calls cost less)
    if (kern is None or qa.ndim != 1 or xa.ndim != 1 or xa.shape[0] == 0 or qa.dtype != np.float64
            or xa.dtype != np.float64 or not cols):
        return np.column_stack([np.interp(q, xp, c) for c in cols])
    F = np.empty((len(cols), xa.shape[0]))
    for c, v in enumerate(cols):
        v = np.asarray(v)
        if v.shape != xa.shape or v.dtype != np.float64:
            return np.column_stack([np.interp(q, xp, c) for c in cols])
        F[c] = v
    return kern(qa, xa, F)


def _build_interp_kernel():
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
            # the last sample at or below x: a few steps on from the previous point's (queries mostly come in
            # order), else bisection over what is left
            if j > m - 1:
                j = m - 1
            if xp[j] <= x:
                steps = 0
                while j + 1 < m and xp[j + 1] <= x and steps < 8:
                    j += 1
                    steps += 1
                if j + 1 < m and xp[j + 1] <= x:
                    lo, hi = j + 1, m
                    while lo < hi:
                        mid = lo + ((hi - lo) >> 1)
                        if x >= xp[mid]:
                            lo = mid + 1
                        else:
                            hi = mid
                    j = lo - 1
            else:
                lo, hi = 0, j
                while lo < hi:
                    mid = lo + ((hi - lo) >> 1)
                    if x >= xp[mid]:
                        lo = mid + 1
                    else:
                        hi = mid
                j = lo - 1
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

    return interp_cols


__all__ = ["interp_columns"]
