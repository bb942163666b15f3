"""Passes read on the raw take: what the smoothing of :func:`retime.follow.follow_keys` cuts.

Passes are read on the smoothed take, which keeps a shaky hand's wobble
from making several crossings of a key's line.  A quick flick out to a
point and back, or a small loop, lasts a few samples, and the smoothing
cuts it: the smoothed take then crosses the key's line far from its point,
while the pen itself went there.  :func:`raw_passes` reads such keys again
on the raw samples.  :func:`crossings` (the crossings of a line, between
samples) is shared with :mod:`retime.follow`.
"""

from __future__ import annotations

import numpy as np

from retime.interp import interp_columns


def crossings(g: np.ndarray, t: np.ndarray, level: float, up: bool) -> np.ndarray:
    """Times (interpolated) at which ``g`` crosses ``level`` upwards (or downwards).

    Parameters
    ----------
    g : ndarray, shape (n,)
        Samples of a signal.
    t : ndarray, shape (n,)
        Their times, seconds, increasing.
    level : float
    up : bool
        Upward crossings (below, then at or above ``level``), else downward.

    Returns
    -------
    ndarray, shape (c,)
        Seconds, in order.
    """
    a, b = g[:-1] - level, g[1:] - level
    m = (a < 0) & (b >= 0) if up else (a >= 0) & (b < 0)
    k = np.nonzero(m)[0]
    if k.size == 0:
        return np.zeros(0)
    f = a[k] / (a[k] - b[k])
    return t[k] + f * (t[k + 1] - t[k])


def raw_passes(T: np.ndarray, dist: np.ndarray, is_pass: np.ndarray, raw: np.ndarray, t: np.ndarray,
               j_lo: np.ndarray, j_hi: np.ndarray, P: np.ndarray, t_in: np.ndarray, t_out: np.ndarray,
               level: float, far: float = 1.0, near: float = 0.5) -> None:
    """Passes the smoothing cut, read again on the raw take (``T`` and ``dist`` in place).

    A pass (``is_pass``, shape (k,) bool) read on the smoothed take ``dist`` more than ``far`` shakes
    (``level``, pixels) from its key's point, where the raw take (shape (n, 2), pixels; times ``t``, s)
    crosses the point's line within ``near`` shakes of it in the same window (samples
    ``j_lo[q]..j_hi[q]``): the pen went there and the smoothing cut the corner it made (a quick flick, a
    small loop), so the raw crossing nearest the point times the key.  ``P``, ``t_in``, ``t_out``: the keys'
    points and unit directions in and out (the normal of a key's line is their sum), shape (k, 2).
    """
    for q in np.nonzero((dist > far * level) & is_pass)[0]:
        d = _unit(t_in[q] + t_out[q])
        if not np.any(d):
            continue
        a, b = int(j_lo[q]), int(j_hi[q]) + 1
        X, tt = raw[a:b], t[a:b]
        cr = crossings((X - P[q]) @ d, tt, 0.0, True)
        if cr.size == 0:
            continue
        xc = interp_columns(cr, tt, [X[:, c] for c in range(X.shape[1])])
        dc = np.linalg.norm(xc - P[q], axis=1)
        j = int(np.argmin(dc))
        if dc[j] <= near * level:
            T[q], dist[q] = cr[j], dc[j]


def _unit(v: np.ndarray) -> np.ndarray:
    """``v`` (shape (2,)) over its length (as it is where the length is 0)."""
    n = np.linalg.norm(v, axis=-1, keepdims=True)
    return v / np.where(n > 0, n, 1.0)
