"""When the pen leaves a point where it rests, read on its speed and again on its raw samples.

The readings of :mod:`retime.stops` that follow the pen's speed rather than
its distance from the rest:

:func:`onset_by_speed`
    the onset of its motion on its (smoothed) speed along the way out,
    extrapolated to the resting speed: for a hand that creeps while it rests,
    and the start, where the pen may land beside the point and glide onto it;
:func:`refine_onset`
    any estimate read again on the raw samples: a rest, then the cubic rise
    of a minimum-jerk movement, fitted by least squares.

Every threshold scales with the pen's shake (:func:`retime.shake.jitter_level`).
"""

from __future__ import annotations

import itertools

import numpy as np

from retime.quantiles import median
from retime.stops import path_offsets, power_onset, shows_rest, still_until


def onset_by_speed(
    t: np.ndarray,
    X: np.ndarray,
    direction: np.ndarray,
    j_rest: int,
    j_move: int,
    reach: float,
    noise: float,
    min_rest: float = 0.1,
    smooth: float = 0.015,
    slide: float = 0.0,
    path: tuple[np.ndarray, np.ndarray] | None = None,
    exact: bool = False,
) -> float | None:
    """When the pen leaves (or reaches) a point where it rests: the onset of its motion, extrapolated.

    Read on the pen's speed along ``direction`` (smoothed over ``smooth``
    seconds), not on its distance from the rest: a hand that has come to
    rest still creeps and shakes, which moves it a few pixels but never
    fast.  The pen eases out of a rest, its speed growing like
    ``(t − t0)^q`` (``q = 2`` for a minimum-jerk start, 1 for a constant
    push): over the rise from 5 % to 40 % of the first movement's peak
    speed above the resting speed, ``(v − v_rest)^(1/q)`` is fitted by a
    straight line in time for ``q`` in {1, 1.5, 2} (the best fit wins) and
    extrapolated to the resting speed.

    Parameters
    ----------
    t, X, direction, j_rest, j_move
        As for :func:`retime.stops.rest_edge`: sample times (n,), seconds;
        pen positions (n, d), pixels; the unit direction (d,) it leaves in;
        a sample where it rests, and one where it is well on its way.
    reach : float
        Distance, pixels, of the first key along the way (unused beyond a
        sanity bound: the pen must get 1 % of it away).
    noise : float
        The pen's shake, pixels (:func:`retime.shake.jitter_level`).
    min_rest : float
        Seconds of rest needed from ``j_rest`` on (else there is no onset
        to find: the pen is already moving).
    smooth : float
        Gaussian smoothing of the positions before the speed, seconds.
    slide : float
        Seconds after ``j_rest`` (towards ``j_move``) within which the rest
        may begin instead: a pen that lands beside the point and glides
        onto it rests only after that (tried in steps of half
        ``min_rest``, while the pen has covered under a tenth of
        ``reach`` along ``direction``).
    path : (ndarray, ndarray), optional
        The path's points from the point on, shape (m, d), pixels, and
        their arc positions, shape (m,): a pen that has so far run along
        it (within two shakes, at least half a pixel) and moved forward on
        it by more than that is tracing it, not gliding onto the point (a
        path that sets off and turns back at once, traced exactly), so no
        later rest is looked for.
    exact : bool
        The take is the path itself: its velocity's turns are no shiver
        (:func:`retime.stops.shows_rest`).

    Returns
    -------
    float or None
        Seconds; None when the samples do not show a rest and an onset.
    """
    out = _onset_from(t, X, direction, j_rest, j_move, reach, noise, min_rest, smooth, exact)
    if out is not None or not slide > 0:
        return out
    step = 1 if j_move >= j_rest else -1
    js = np.arange(j_rest, j_move + step, step)
    since = step * (t[js] - t[j_rest])  # seconds from the first candidate, in search order
    g0 = float(X[j_rest] @ direction)
    for k in itertools.count(1):
        i = int(np.searchsorted(since, k * 0.5 * min_rest))
        if i >= js.size or since[i] > slide:
            return None
        j = int(js[i])
        if step * (float(X[j] @ direction) - g0) > 0.1 * reach:
            return None
        if path is not None and traces(X[js[: i + 1]], path, max(2.0 * noise, 0.5)):
            return None
        out = _onset_from(t, X, direction, j, j_move, reach, noise, min_rest, smooth, exact)
        if out is not None:
            return out


def traces(P: np.ndarray, path: tuple[np.ndarray, np.ndarray], tol: float) -> bool:
    """Whether pen samples ``P`` (n, 2) lie within ``tol`` pixels of ``path`` (points (m, 2), arcs (m,)) and
    move forward along it by more than ``tol``."""
    if P.shape[0] < 2 or path[0].shape[0] < 2 or P.shape[1] != 2:
        return False
    s, d2 = path_offsets(P, path)
    return float(np.sqrt(np.max(d2))) <= tol and float(s[-1] - s[0]) > tol


def _onset_from(t: np.ndarray, X: np.ndarray, direction: np.ndarray, j_rest: int, j_move: int, reach: float,
                noise: float, min_rest: float, smooth: float, exact: bool = False) -> float | None:
    """:func:`onset_by_speed` with the rest beginning at ``j_rest``."""
    from retime.smooth import gaussian_rows

    step = 1 if j_move >= j_rest else -1
    js = np.arange(j_rest, j_move + step, step)
    if js.size < 6:  # (a 30 Hz webcam gives 3 samples in 0.1 s)
        return None
    tt = t[js]
    dt = median(np.abs(np.diff(tt)))
    if not dt > 0:
        return None
    P = gaussian_rows(X[js].astype(np.float64), max(smooth / dt, 0.5))
    g = P @ direction
    v = np.gradient(g, tt * step)  # progress speed, positive away from the rest (in search order)
    rest_n = int(np.searchsorted(step * (tt - tt[0]), min_rest))
    if rest_n < 3 or rest_n >= js.size - 2:
        return None
    v_rest = median(np.abs(v[:rest_n]))
    jp = rest_n + first_peak(v[rest_n:])
    v_peak = float(v[jp])
    if not v_peak > 5.0 * v_rest + 1e-12 or abs(g[jp] - g[0]) < max(0.01 * reach, 2.0 * noise):
        return None
    # the pen must really rest at first: no fast motion in the rest stretch, and no steady progress along the
    # way out (a slow start that eases out of the first key is motion, not a rest)
    if float(np.max(np.abs(v[:rest_n]))) > 0.25 * v_peak:
        return None
    # (and it shivers there, or stands still before it sets off: a pen gliding smoothly from its first sample to
    # the movement's peak, as a path traced exactly from a moving start, never rested; nor one that turns only
    # where the path does, the take being the path itself)
    if not shows_rest(t[js[: jp + 1]], X[js[: jp + 1]], exact):
        return None
    if abs(float(g[rest_n] - g[0])) > max(3.0 * noise, 1.0):
        return None
    # (nor across it: a pen that already runs where the path turns makes little progress along the way out)
    if float(np.max(np.sum((P[:rest_n] - P[0]) ** 2, axis=1))) > max(3.0 * noise, 0.1 * reach, 1.0) ** 2:
        return None
    # a rest seen without noise: read directly where the pen first moves (as in :func:`rest_edge`)
    still = still_until(t, X, js, rest_n, max(2.0 * noise, 0.5), reach)
    if still is not None:
        return still

    rise = v[: jp + 1] - v_rest
    lo, hi = 0.05 * (v_peak - v_rest), 0.4 * (v_peak - v_rest)
    above = np.nonzero(rise >= hi)[0]
    jb = int(above[0]) if above.size else jp
    below = np.nonzero(rise[:jb] <= lo)[0]
    if below.size == 0:
        return None
    ja = int(below[-1])
    # (one movement's rise: where its speed first falls back by a quarter, a hesitation on the way that the first
    # movement's peak, which only a fall by half ends, runs over, the rise is read up to 40 % of its own top)
    run = np.maximum.accumulate(rise[ja : jb + 1])
    fell = np.nonzero((rise[ja : jb + 1] < 0.75 * run) & (run > lo))[0]
    if fell.size:
        top = float(run[int(fell[0])])
        jb = ja + int(np.argmax(rise[ja : jb + 1] >= 0.4 * top))
    sel = np.arange(ja, jb + 1)
    sel = sel[rise[sel] > 0]
    if sel.size < 3:
        return float(tt[ja])
    x = tt[sel]
    best = power_onset(x, rise[sel], (1.0, 1.5, 2.0), step)
    if best is None:
        return None
    t0 = float(best[1])
    # a pen easing out of the first sample (no rest at all) extrapolates, on its own speed, to that sample
    raw = power_onset(x, np.maximum(v[sel], 1e-12), (1.0, 1.5, 2.0), step)
    if raw is not None and step * (raw[1] - float(tt[0])) < 2.5 * dt:
        return None
    lim_a, lim_b = float(tt[0]), float(tt[jb])
    return float(np.clip(t0, min(lim_a, lim_b), max(lim_a, lim_b)))


def first_peak(v: np.ndarray, least: float = 0.25, drop: float = 0.5) -> int:
    """Index of the first movement's peak in the speeds ``v`` (n,): the fastest sample before the speed, having
    reached ``least`` of its overall peak, falls below ``drop`` of the fastest so far (a second movement, or the
    slowing into the next key, follows); the overall peak where it never does."""
    top = float(np.max(v))
    run = np.maximum.accumulate(v)
    ended = np.nonzero((run >= least * top) & (v < drop * run))[0]
    end = int(ended[0]) if ended.size else v.shape[0]
    return int(np.argmax(v[:end]))


def refine_onset(t: np.ndarray, X: np.ndarray, direction: np.ndarray, t_est: float, j_rest: int, j_move: int,
                 noise: float, reach: float, before: float = 0.1, search: float = 0.06, power: float = 3.0,
                 clear: float = 6.0) -> float | None:
    """An onset read again on the pen's raw progress: a rest, then a minimum-jerk rise, fitted by least squares.

    Out of a rest, a minimum-jerk movement covers ``10 D τ³ − …`` of its
    distance ``D`` (``τ`` its fraction of the movement's duration), so near
    the onset the progress grows like ``a (t − t0)³``.  The estimates from
    speed (:func:`onset_by_speed`, which smooths the positions first) and
    from thresholds (:func:`rest_edge`, which waits for the pen to leave its
    shake) are late or early by however long an abrupt or a slow rise takes
    to show through the smoothing or the threshold.  Here the progress
    ``g`` along ``direction`` of the raw samples, from ``before`` seconds
    before ``t_est`` until the pen is ``clear`` times its shake (at least
    1 px, at most a tenth of ``reach``) on its way, is fitted by
    ``c + a max(t − t0, 0)^power`` for every ``t0`` within ``search``
    seconds of ``t_est`` (steps of a tenth of a sample); the shake averages
    out over the samples.  The search is a trust region: a correction of
    the first estimate's bias, a few smoothing widths at most (a best fit
    at its edge is taken there; measured on the performer model, letting
    it range over 0.15 s gave worse stops).

    Parameters
    ----------
    t, X
        Sample times (n,), seconds, and pen positions (n, d), pixels, as for
        :func:`retime.stops.rest_edge`.
    direction : ndarray, shape (d,)
        Unit direction of the motion away from the rest, in search order
        (for an arrival, the way back from the resting point).
    t_est : float
        The onset as estimated before, seconds.
    j_rest, j_move : int
        Samples where the pen rests and where it is well on its way (an
        arrival: ``j_move < j_rest``, and the search runs backwards in time).
    noise : float
        The pen's shake, pixels (:func:`retime.shake.jitter_level`).
    reach : float
        Distance of the movement's first key, pixels.
    before, search : float
        Seconds of rest fitted, and how far from ``t_est`` the onset may move.
    power : float
        Exponent of the rise (3: minimum jerk).
    clear : float
        Where the fit ends: this many times ``noise`` from the rest.

    Returns
    -------
    float or None
        Seconds; None when the samples do not allow the fit (too few of
        them, or no noise at all: the direct reading of
        :func:`retime.stops.still_until` is exact then).
    """
    step = 1 if j_move >= j_rest else -1
    js = np.arange(j_rest, j_move + step, step)
    if js.size < 8:
        return None
    tt = t[js]
    u = step * (tt - t_est)  # seconds after the estimate, in search order
    g = X[js] @ direction
    rest = (u <= -0.02) & (u >= -before)
    if int(np.sum(rest)) < 3:
        return None
    if float(np.ptp(g[rest])) <= 1e-9 * max(1.0, float(np.max(np.abs(g[rest])))):
        return None
    g0 = median(g[rest])
    clear_px = min(max(clear * noise, 1.0), max(0.1 * reach, 1.0))
    away = np.nonzero((u > 0) & (g - g0 > clear_px))[0]
    if away.size == 0:
        return None
    sel = (u >= -before) & (np.arange(js.size) <= int(away[0]))
    if int(np.sum(sel & (u > 0))) < 2:
        return None
    uu, gg = u[sel], g[sel] - g0
    dt = median(np.abs(np.diff(tt)))
    cand = np.arange(-search, search + 1e-12, max(dt / 10.0, 1e-4))
    # gg = c + a B for each candidate onset, B = max(uu - t0, 0)^power: closed-form least squares per row
    B = np.maximum(uu[None, :] - cand[:, None], 0.0) ** power  # (candidates, samples)
    N = uu.shape[0]
    sb, sbb = B.sum(axis=1), (B * B).sum(axis=1)
    sg, sbg = float(gg.sum()), B @ gg
    det = N * sbb - sb * sb
    ok = det > 1e-300
    a = np.where(ok, (N * sbg - sb * sg) / np.where(ok, det, 1.0), 0.0)
    c = (sg - a * sb) / N
    res = ((gg[None, :] - c[:, None] - a[:, None] * B) ** 2).sum(axis=1)
    res = np.where(ok & (a > 0), res, np.inf)
    k = int(np.argmin(res))
    if not np.isfinite(res[k]):
        return None
    return float(t_est + step * cand[k])
