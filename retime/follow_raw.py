"""Passes read on the raw take: what the smoothing of :func:`retime.follow.follow_keys` cuts.

Passes are read on the smoothed take, which keeps a shaky hand's wobble
from making several crossings of a key's line.  A quick flick out to a
point and back, or a small loop, lasts a few samples, and the smoothing
cuts it: the smoothed take then crosses the key's line far from its point,
while the pen itself went there.  :func:`raw_passes` reads such keys again
on the raw samples.  :func:`crossings` (the crossings of a line, between
samples) and :func:`unit` are shared with :mod:`retime.follow`, and
:func:`device_step` (a mouse's pixel, on the grid :func:`grid_step` finds) with :mod:`retime.anchors`.

A pen that rests at a key's point (a mouse held still at a corner, as
people drawing with one do for a quarter of a second or more) is read
where it crossed the key's line or turned, which is the rest's first or
last moment.  :func:`rest_middles` reads such keys at the middle of the
visit instead.
"""

from __future__ import annotations

import numpy as np

from retime.contour import row_norms
from retime.interp import interp_columns
from retime.performance import STILL_GAP

#: A visit to a key's point: the samples within this many of the take's least position steps of it
VISIT_STEPS = 1.01
#: A rest holds its position at least this many times as long as the pen held the positions either side
#: (a mouse creeping a pixel at a time holds each about as long as the last)
REST_OVER_STEPS = 2.0


def device_step(screen: np.ndarray, X: np.ndarray | None) -> float:
    """The device's position step on the motion path's screen, pixels: 0 unless the raw positions lie on a grid.

    A mouse reports whole pixels of its window, and the studio scales them into the viewport: the take's raw
    positions (``screen``, shape (n, 2), pixels as the take gives them) then lie on a square grid
    (:func:`grid_step`) of step 1 / scale.  Where they lie on one of at least :data:`COARSE_GRID` pixels, the
    least non-zero step between samples of ``X`` (shape (n, 2): the same samples under the correspondence's
    normalisation, pixels).  0 without ``X``, with two samples, or off such a grid (a device that reports
    fractions, or a pen tablet's counts, finer than that: its readings are those of a continuous pen).
    """
    if X is None or screen.shape[0] <= 2:
        return 0.0
    if not grid_step(screen) >= COARSE_GRID:
        return 0.0
    return least_step(X)


def least_step(X: np.ndarray) -> float:
    """The least non-zero step between consecutive samples ``X`` (shape (n, d)), in their unit; 0 if none moves."""
    d = row_norms(np.diff(X, axis=0))
    d = d[d > 0]
    return float(d.min()) if d.size else 0.0


def position_runs(X: np.ndarray) -> np.ndarray:
    """The first sample of each run of consecutive samples ``X`` (shape (n, d), n >= 1) at one position, (r,) int.

    The first is 0; run ``i`` ends where run ``i + 1`` begins (the last at ``n``).
    """
    return np.concatenate([[0], np.nonzero(np.any(X[1:] != X[:-1], axis=1))[0] + 1])


#: least step, pixels of the take, of a grid whose device is read as one that rounds (:func:`device_step`)
COARSE_GRID = 0.5
#: tolerance, as a fraction of the step (of the position's count of steps, if more), of a position's place on a grid
GRID_TOL = 1e-6
#: relative tolerance of a grid's steps along the two axes agreeing (square pixels)
SQUARE_TOL = 1e-3


def grid_step(xy: np.ndarray) -> float:
    """The step of the square grid that positions ``xy`` (shape (n, 2), n >= 2) lie on, or 0 where there is none.

    Along each axis that moves, every position less the first is a whole number (to :data:`GRID_TOL`) of
    the least non-zero difference between consecutive samples; that step is the same on both axes (square
    pixels, to :data:`SQUARE_TOL`).  Whole pixels, whole counts and anything scaled and shifted from them
    give a grid; a device that reports fractions gives none.  The step, in the unit of ``xy``.
    """
    steps = []
    for c in range(xy.shape[1]):
        dv = np.abs(np.diff(xy[:, c]))
        nz = dv[dv > 0]
        if nz.size == 0:
            continue
        m = float(nz.min())
        r = (xy[:, c] - xy[0, c]) / m
        if not float(np.max(np.abs(r - np.round(r)))) <= GRID_TOL * max(1.0, float(np.max(np.abs(r)))):
            return 0.0
        steps.append(m)
    if not steps or (len(steps) == 2 and abs(steps[0] - steps[1]) > SQUARE_TOL * max(steps)):
        return 0.0
    return float(min(steps))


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


def rest_middles(T: np.ndarray, dist: np.ndarray, raw: np.ndarray, t: np.ndarray, j_lo: np.ndarray,
                 j_hi: np.ndarray, P: np.ndarray, is_turn: np.ndarray, d_turn: np.ndarray) -> None:
    """Keys read in a visit to their point that holds a rest, timed at its middle (``T``, ``dist`` in place).

    A pen held still at a key's point for a while is there the whole time, and a crossing of the key's line (or
    its closest approach, or a turn just beyond it) is the rest's first or last moment.  The *visit* is the run
    of raw samples (``raw``, shape (n, 2), pixels; times ``t``, s) about the reading ``T[q]`` within
    :data:`VISIT_STEPS` of the take's least non-zero position step of the point ``P[q]`` (shape (k, 2)): the
    point, to the device's resolution (a mouse's pixel; a device that reports fractions steps far below its
    shake, and its visits are its exact repeats).  Its *rest* samples repeat one position for at least
    :data:`retime.performance.STILL_GAP` seconds and :data:`REST_OVER_STEPS` times as long as the pen held
    the positions before and after it (a mouse's pause, filled in by :func:`retime.performance.fill_still_gaps`,
    or a still pen that streams; a mouse creeping a pixel at a time holds each about as long as the last).
    A pass whose visit holds any is timed at the visit's middle (its first and last samples: a mouse that
    rests on one side of the point, then creeps on past it, rested near it but not at it).
    A turn (``is_turn``, shape (k,) bool; ``d_turn``, shape (k, 2), the unit direction into it) only where the
    pen rests at its furthest reach into the turn over the key's window, and then at the middle of every
    visit sample at that reach: a mouse that creeps into the tip of its hook rests on the way, and the tip
    times the turn.  A rest that is nearer a neighbouring key's point than this key's (keys baked a pixel
    apart) is that key's; a visit that reaches the edge of the key's window (samples ``j_lo[q]..j_hi[q]``)
    cannot be seen whole.  Both are left as read.  ``dist[q]``: the visit's least distance from the point,
    pixels.
    """
    n = raw.shape[0]
    if n < 3 or T.shape[0] == 0:
        return
    s_run = position_runs(raw)
    if s_run.shape[0] == n:
        return  # (no position repeats)
    e_run = np.append(s_run[1:], n) - 1  # (each run's last sample)
    held = np.diff(np.concatenate([t[s_run], t[-1:]]))  # (from its first report to the next position's)
    nb = np.maximum(np.concatenate([[0.0], held[:-1]]), np.concatenate([held[1:], [0.0]]))
    long = (t[e_run] - t[s_run] >= STILL_GAP) & (held >= REST_OVER_STEPS * nb)
    if not long.any():
        return
    rest = np.repeat(long, e_run - s_run + 1)  # (n,): the samples of a rest
    near = VISIT_STEPS * least_step(raw)
    R, k = raw[s_run[long]], T.shape[0]
    by = max(1, 1_000_000 // R.shape[0])  # (keys at a time against every rest: a bounded distance matrix)
    cand = np.concatenate([np.nonzero(np.any(np.sum((P[c : c + by, None, :] - R[None, :, :]) ** 2, axis=2)
                                             <= near * near, axis=1))[0] + c for c in range(0, k, by)])
    for q in cand.tolist():
        a, b = int(j_lo[q]), int(j_hi[q]) + 1
        X, tt = raw[a:b], t[a:b]
        dd = row_norms(X - P[q])
        j = min(max(int(np.searchsorted(tt, T[q], side="right")) - 1, 0), b - a - 1)
        if j + 1 < b - a and dd[j + 1] < dd[j]:
            j += 1
        if dd[j] > near:
            continue
        out = dd > near
        lo, hi = np.nonzero(out[:j])[0], np.nonzero(out[j:])[0]
        if not (lo.size and hi.size):
            continue
        i0, i1 = int(lo[-1]) + 1, j + int(hi[0]) - 1
        still = rest[a + i0 : a + i1 + 1]
        if not still.any():
            continue
        if is_turn[q]:  # (the pen's furthest reach into the turn over the window, at rest there: every sample there)
            g = (X - P[q]) @ d_turn[q]
            tip = g[i0 : i1 + 1] >= float(g.max()) - 1e-9 * near
            if not (still & tip).any():
                continue
            still = tip
        r = np.nonzero(still)[0]
        # (the rest is this key's: no neighbouring key's point is nearer it, as on keys baked a pixel apart)
        Rq = X[i0 + r]
        d_own = row_norms(Rq - P[q])
        if any(np.any(row_norms(Rq - P[o]) < d_own) for o in (q - 1, q + 1) if 0 <= o < k):
            continue
        # (a pass: the visit's middle, the pen's way in and out of the rest within the step of the point included; a
        # turn: the middle of its tip)
        j0, j1 = (i0 + r[0], i0 + r[-1]) if is_turn[q] else (i0, i1)
        T[q], dist[q] = 0.5 * (tt[j0] + tt[j1]), float(dd[i0 : i1 + 1].min())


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
