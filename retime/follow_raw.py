"""Passes read on the raw take: what the smoothing of :func:`retime.follow.follow_keys` cuts.

Passes are read on the smoothed take, which keeps a shaky hand's wobble
from making several crossings of a key's line.  A quick flick out to a
point and back, or a small loop, lasts a few samples, and the smoothing
cuts it: the smoothed take then crosses the key's line far from its point,
while the pen itself went there.  :func:`raw_passes` reads such keys again
on the raw samples.  :func:`crossings` (the crossings of a line, between
samples) and :func:`unit` are shared with :mod:`retime.follow`, and
:func:`device_step` (a mouse's whole pixel) with :mod:`retime.anchors`.
"""

from __future__ import annotations

import numpy as np

from retime.contour import row_norms
from retime.interp import interp_columns


def device_step(screen: np.ndarray, X: np.ndarray | None) -> float:
    """The device's position step on the motion path's screen, pixels: 0 unless every raw position is whole.

    A mouse reports whole pixels; where the take's raw positions (``screen``, shape (n, 2), pixels as the
    device gave them) are all whole numbers, the least non-zero step between samples of ``X`` (shape (n, 2):
    the same samples under the correspondence's normalisation, pixels).  0 without ``X`` or with two samples.
    """
    if X is None or screen.shape[0] <= 2 or not bool(np.all(screen == np.round(screen))):
        return 0.0
    d = np.sqrt(np.sum(np.diff(X, axis=0) ** 2, axis=1))
    d = d[d > 0]
    return float(d.min()) if d.size else 0.0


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
               level: float, far: float = 1.0, near: float = 0.5, smooth: np.ndarray | None = None) -> None:
    """Passes the smoothing cut, read again on the raw take (``T`` and ``dist`` in place).

    A pass (``is_pass``, shape (k,) bool) read on the smoothed take ``dist`` more than ``far`` shakes
    (``level``, pixels) from its key's point, where the raw take (shape (n, 2), pixels; times ``t``, s)
    crosses the point's line within ``near`` shakes of it in the same window (samples
    ``j_lo[q]..j_hi[q]``): the pen went there and the smoothing cut the corner it made (a quick flick, a
    small loop), so the raw crossing nearest the point times the key.  A flick that reaches the point and
    turns back on the same side of its line crosses it nowhere near: where the raw take turns back along the
    key's direction (:func:`turn_backs`) within ``near`` shakes of the point, at a sample the smoothing
    (``smooth``, the smoothed take, shape (n, 2); without it, no such reading) moved by more than that, the
    turn nearest the point times the key (a tremor's wobble along the way, which the smoothing hardly
    moves, does not).  ``P``, ``t_in``, ``t_out``: the keys' points and unit directions in and out (the
    normal of a key's line is their sum), shape (k, 2).
    """
    for q in np.nonzero((dist > far * level) & is_pass)[0]:
        d = unit(t_in[q] + t_out[q])
        if not np.any(d):
            continue
        a, b = int(j_lo[q]), int(j_hi[q]) + 1
        X, tt = raw[a:b], t[a:b]
        cr = crossings((X - P[q]) @ d, tt, 0.0, True)
        if cr.size:
            xc = interp_columns(cr, tt, [X[:, c] for c in range(X.shape[1])])
            dc = np.linalg.norm(xc - P[q], axis=1)
            j = int(np.argmin(dc))
            if dc[j] <= near * level:
                T[q], dist[q] = cr[j], dc[j]
                continue
        if smooth is None:
            continue
        # (a flick that reaches the point and turns back on the same side of its line, a turn the smoothing moved
        # by more than that: when it turned there)
        j = turn_backs((X - P[q]) @ d)
        r = np.linalg.norm(X[j] - P[q], axis=1)
        ok = np.nonzero((r <= near * level) & (np.linalg.norm(X[j] - smooth[a + j], axis=1) > near * level))[0]
        if ok.size:
            m = int(ok[np.argmin(r[ok])])
            T[q], dist[q] = tt[j[m]], r[m]


def sided_passes(T: np.ndarray, dist: np.ndarray, is_turn: np.ndarray, smooth: np.ndarray, raw: np.ndarray,
                 t: np.ndarray, j_lo: np.ndarray, j_hi: np.ndarray, P: np.ndarray, t_in: np.ndarray,
                 t_out: np.ndarray, level: float, far: float = 1.0, near: float = 0.5) -> None:
    """Passes read on the wrong side of a neighbouring turn, read again on their side (``T``, ``dist`` in place).

    A pass (not ``is_turn``, shape (k,) bool) whose reading ``T`` (s) lies after the next key's, a turn, or
    before the previous key's, a turn: where the pen shakes over keys closer together than its shake, a
    pass's line can be crossed on the other side of a turn a few pixels away, and the turn, read at the
    pen's own turning point, is surer.  Among the crossings of the key's line on its side of the turn (and in
    its window, samples ``j_lo[q]..j_hi[q]``), the smoothed take's (``smooth``, shape (n, 2), pixels) within
    ``far`` shakes (``level``, pixels) of the point, else the raw take's (``raw``) within ``near`` shakes
    (or the raw samples where it turns back along the key's direction, :func:`turn_backs`, as near), the
    one nearest the point times the key; without any the reading stays.  ``t`` (shape (n,)): the
    samples' times, s; ``P``, ``t_in``, ``t_out``: the keys' points and unit directions in and out, shape (k, 2).
    """
    k = T.shape[0]
    for q in range(k):
        if is_turn[q]:
            continue
        lo = float(T[q - 1]) if q > 0 and is_turn[q - 1] and T[q] < T[q - 1] else -np.inf
        hi = float(T[q + 1]) if q + 1 < k and is_turn[q + 1] and T[q] > T[q + 1] else np.inf
        d = unit(t_in[q] + t_out[q])
        if (lo == -np.inf and hi == np.inf) or not np.any(d):
            continue
        a, b = int(j_lo[q]), int(j_hi[q]) + 1
        tt = t[a:b]
        for X, tol, backs in ((smooth[a:b], far * level, False), (raw[a:b], near * level, True)):
            g = (X - P[q]) @ d
            cr = crossings(g, tt, 0.0, True)
            if backs:  # (the raw take: also where it reaches the point and turns back, :func:`raw_passes`)
                cr = np.concatenate([cr, tt[turn_backs(g)]])
            cr = cr[(cr > lo) & (cr < hi)]
            if cr.size == 0:
                continue
            dc = np.linalg.norm(interp_columns(cr, tt, [X[:, c] for c in range(X.shape[1])]) - P[q], axis=1)
            j = int(np.argmin(dc))
            if dc[j] <= tol:
                T[q], dist[q] = cr[j], dc[j]
                break


def turn_backs(g: np.ndarray) -> np.ndarray:
    """The inner samples of ``g`` (shape (n,)) where it turns back: stops rising and falls, or the reverse.

    Flat steps are passed over (a device that reports whole pixels): every sample of a flat top or
    bottom between a rise and a fall counts, a pause on the way does not.  Indices, increasing, shape (c,).
    """
    n = g.shape[0]
    if n < 3:
        return np.zeros(0, dtype=np.int64)
    sg = np.sign(np.diff(g))  # (n - 1,): the step into sample i + 1
    at = np.arange(n - 1)
    last = np.maximum.accumulate(np.where(sg != 0, at, -1))  # the last moving step at or before each step
    nxt = np.minimum.accumulate(np.where(sg != 0, at, n - 1)[::-1])[::-1]  # the first at or after
    i = np.arange(1, n - 1)  # sample i: steps i - 1 (into it) and i (out of it)
    before, after = last[i - 1], nxt[i]
    ok = (before >= 0) & (after < n - 1)
    turn = np.zeros(n - 2, dtype=bool)
    turn[ok] = sg[before[ok]] != sg[after[ok]]
    return i[turn]


def unit(v: np.ndarray) -> np.ndarray:
    """``v`` (shape (d,) or (n, d)) over its length, row by row (as it is where the length is 0)."""
    if v.ndim == 2 and 0 < v.shape[1] <= 8:  # row_norms: np.linalg.norm's very sums, without its overhead
        n = row_norms(v)[:, None]
    else:
        n = np.linalg.norm(v, axis=-1, keepdims=True)
    return v / np.where(n > 0, n, 1.0)
