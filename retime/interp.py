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
(``tests/test_interp.py``).  Without numba, numpy runs column by column.  The kernels:
:mod:`retime.interp_kernels`.
"""

from __future__ import annotations

import numpy as np

from retime.jit import compiled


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
    from retime.interp_kernels import interp_cols

    return interp_cols


__all__ = ["interp_columns"]
