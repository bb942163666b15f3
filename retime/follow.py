"""Key times that follow the pen: each key gets the moment the performer passed its point.

A correspondence (a dense alignment or a few matched features) says
roughly where on the take each part of the motion path was performed.
Spreading time between sparse correspondences by arc-length fraction, as
the paper does, loses whatever the pen did in between: a pause inside a
segment, a hook at a reversal that adds arc the path does not have, the
pen slowing into a corner.  This module reads each key's time off the take
itself, at full sample resolution, near where the coarse map puts it:

``pass``
    the path runs through the key (its direction turns by less than
    ``turn_angle``): the key's time is when the pen crosses the line
    through the key's point normal to the path (interpolated between
    samples, so neither the sample rate nor a lateral wobble matters).
    Where the pen crosses that line several times (it dwelt at the key),
    the middle of the first and last crossing.
``turn``
    the path turns sharply or reverses at the key (a bounce, a corner, an
    out-and-back with zero tangents): the key's time is the pen's own
    turning point, the middle of the span over which the pen is within
    ``level`` pixels of its furthest reach into the corner (so a dwell or
    a small hook at the reversal is centred, not cut at one side).

Every threshold scales with the path's size on screen.  The coarse map
only chooses the search window: half the way to each neighbouring key,
so it may be off by almost half a key spacing without changing a result.
"""

from __future__ import annotations

import importlib
import math
from dataclasses import dataclass

import numpy as np

from retime.follow_bends import bend_passes
from retime.follow_raw import crossings, raw_passes, rest_middles, sided_passes, unit
from retime.interp import interp_columns
from retime.jit import compiled
from retime.paths import MotionPath, TimingPath
from retime.shake import difference_noise, jitter_level

PASS, TURN = "pass", "turn"


@dataclass
class KeyTimes:
    """Performance times of keys read off the take (:func:`follow_keys`).

    Attributes
    ----------
    T : ndarray, shape (k,)
        Seconds of performance time (from the take's first sample), non-decreasing.
    confidence : ndarray, shape (k,)
        0..1 from the pen's distance to the key's point at ``T`` after
        alignment, relative to the path's size.
    kind : list of str
        ``"pass"`` or ``"turn"`` per key.
    distance : ndarray, shape (k,)
        That distance, pixels of the motion path's view.
    """

    T: np.ndarray
    confidence: np.ndarray
    kind: list[str]
    distance: np.ndarray


def key_directions(motion: MotionPath, idx: np.ndarray, reach: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Unit directions in which the path arrives at and leaves each key, on screen.

    Parameters
    ----------
    motion : MotionPath
    idx : ndarray of int, shape (k,)
        Motion samples of the keys.
    reach : ndarray, shape (k,)
        Arc distance, pixels, over which each direction is taken.

    Returns
    -------
    t_in, t_out : ndarray, shape (k, 2)
        Unit vectors (zero where the path does not move on that side).
    """
    arc = motion.arc
    au, px, py = motion.distinct_arc()
    s, L = arc[idx], float(arc[-1])

    def at(q: np.ndarray) -> np.ndarray:
        q = np.clip(q, 0.0, L)
        return interp_columns(q, au, (px, py))

    p = motion.screen[idx]
    return unit(p - at(s - reach)), unit(at(s + reach) - p)


def key_direction(motion: MotionPath, i: int, reach: float, arrive: bool) -> np.ndarray:
    """:func:`key_directions` of the one key at motion sample ``i``: the way in (``arrive``) or out, shape (2,).

    The same numbers, on Python floats (for one key numpy's calls cost more
    than the arithmetic): ``np.clip``'s bounds, ``np.interp``'s search and
    formula (with its fallbacks where the slope is not finite), the same
    norm and quotients.  ``reach`` in pixels of arc.
    """
    au, px, py = motion.distinct_arc()
    arc = motion.arc
    s, L = float(arc[i]), float(arc[-1])
    q = s - reach if arrive else s + reach
    q = q if q > 0.0 or q != q else 0.0  # (np.clip: NaN kept, then the lower bound, then the upper)
    q = q if q < L or q != q else L
    x, y = _interp_point(q, au, px), _interp_point(q, au, py)
    p0, p1 = float(motion.screen[i, 0]), float(motion.screen[i, 1])
    v0, v1 = (p0 - x, p1 - y) if arrive else (x - p0, y - p1)
    nrm = math.sqrt(v0 * v0 + v1 * v1)
    nrm = nrm if nrm > 0 else 1.0
    return np.array([v0 / nrm, v1 / nrm])


def _interp_point(x: float, xp: np.ndarray, fp: np.ndarray) -> float:
    """``float(np.interp(x, xp, fp))`` for one ``x`` and distinct increasing ``xp``: numpy's arithmetic."""
    n = xp.shape[0]
    if n == 1:  # (numpy: the one value, whatever x, NaN too)
        return float(fp[0])
    if x != x:
        return x
    j = int(np.searchsorted(xp, x, side="right")) - 1  # the last sample at or below x
    if j < 0:
        return float(fp[0])
    if j >= n - 1 or float(xp[j]) == x:
        return float(fp[min(j, n - 1)])
    x0, x1, f0, f1 = float(xp[j]), float(xp[j + 1]), float(fp[j]), float(fp[j + 1])
    slope = (f1 - f0) / (x1 - x0)
    r = slope * (x - x0) + f0
    if r != r:
        r = slope * (x - x1) + f1
        if r != r and f0 == f1:
            r = f0
    return r


def _key_reach(motion: MotionPath, s_key: np.ndarray, reach_rel: float) -> tuple[np.ndarray, np.ndarray]:
    """The keys' arc positions with the path's ends about them, and the reach of each key's directions.

    Returns
    -------
    s_ext : ndarray, shape (k + 2,)
        0, ``s_key`` (pixels of arc), the path's length.
    reach : ndarray, shape (k,)
        ``reach_rel`` of the path's size, at most 0.45 of the arc to the
        nearer neighbouring key (or end), pixels.
    """
    size = max(motion.size, 1e-300)
    s_ext = np.concatenate([[0.0], s_key, [float(motion.arc[-1])]])
    gaps = np.minimum(s_key - s_ext[:-2], s_ext[2:] - s_key)
    return s_ext, np.maximum(np.minimum(reach_rel * size, 0.45 * gaps), 1e-9 * size)


def _dense_corners(motion: MotionPath, key_idx: np.ndarray, s_key: np.ndarray, reach: np.ndarray, wide: float,
                   cos_turn: float) -> tuple[np.ndarray, np.ndarray]:
    """Keys closer together than a hand's corner: which one the pen turns at, and which it passes.

    A hand turns a corner at its own scale (``wide`` pixels of arc either
    side), whatever the keys do: with a key on every frame a corner spreads
    over several keys, each of which turns only a little within the short
    reach its neighbours leave (and one of them may turn sharply on a
    sub-pixel wiggle).  Among consecutive keys within ``wide`` of each other
    whose directions over ``wide`` turn by more than ``cos_turn`` says (a
    cosine), the one nearest the path's sharpest point there (where the
    chords over ``wide`` either side turn most: :func:`_sharpest_arc`) is
    the corner's turn and the others are passes, on the way in before it and
    on the way out after it.  Keys further apart are left to their own
    directions.

    Returns
    -------
    turn : ndarray of bool, shape (k,)
    side : ndarray of int8, shape (k,)
        -1 for a pass before its corner's turn, +1 after it, 0 elsewhere.
    """
    k = key_idx.shape[0]
    turn, side = np.zeros(k, dtype=bool), np.zeros(k, dtype=np.int8)
    if not np.any(reach < wide):
        return turn, side
    w_in, w_out = key_directions(motion, key_idx, np.full(k, wide))
    wc = np.sum(w_in * w_out, axis=1)
    sharp = (wc < cos_turn) & np.any(w_in, axis=1) & np.any(w_out, axis=1)
    if not np.any(sharp):
        return turn, side
    au, px, py = motion.distinct_arc()
    q = 0
    while q < k:
        if not sharp[q]:
            q += 1
            continue
        r = q
        while r + 1 < k and sharp[r + 1] and s_key[r + 1] - s_key[q] <= wide:
            r += 1
        if r > q or reach[q] < wide:
            # (a corner of one key is turned at it)
            best = q if r == q else q + int(np.argmin(np.abs(s_key[q : r + 1] - _sharpest_arc(au, px, py, s_key[q],
                                                                                                    s_key[r], wide))))
            side[q:best] = -1
            side[best + 1 : r + 1] = 1
            turn[best] = True
        q = r + 1
    return turn, side


def _corner_of(turn: np.ndarray, side: np.ndarray) -> np.ndarray:
    """For each pass beside a dense corner (``side`` -1 or +1, :func:`_dense_corners`), its corner's turn.

    Returns
    -------
    ndarray of int64, shape (k,)
        The index of the key at which that pass's corner turns (the next turn for a pass before it, the
        previous one for a pass after it), -1 for every other key.
    """
    corner = np.full(side.shape[0], -1, dtype=np.int64)
    tq = np.nonzero(turn)[0]
    if tq.size:
        for s, shift in ((-1, 0), (1, -1)):
            qs = np.nonzero(side == s)[0]
            corner[qs] = tq[np.searchsorted(tq, qs) + shift]
    return corner


def _sharpest_arc(au: np.ndarray, px: np.ndarray, py: np.ndarray, s_a: float, s_b: float, wide: float) -> float:
    """Arc position, pixels, in [s_a - wide/2, s_b + wide/2] where the chords ``wide`` either side turn most.

    ``au`` (shape (m,), increasing), ``px``, ``py`` (shape (m,)) are the path's distinct arc positions and
    their screen points (:meth:`retime.paths.MotionPath.distinct_arc`).  On 801 points over the span (a
    corner's keys can be a fraction of a pixel apart); a plateau of equal turns is read at its middle.
    """
    s = np.linspace(s_a - 0.5 * wide, s_b + 0.5 * wide, 801)
    L = float(au[-1])

    def at(x: np.ndarray) -> np.ndarray:
        x = np.clip(x, 0.0, L)
        return interp_columns(x, au, (px, py))

    p = at(s)
    c = np.sum(unit(p - at(s - wide)) * unit(at(s + wide) - p), axis=1)
    top = np.nonzero(c <= c.min() + 1e-12)[0]
    return float(s[int(round(0.5 * (top[0] + top[-1])))])


def _vertex(t: np.ndarray, g: np.ndarray) -> float:
    """Time of the vertex of the parabola through three samples (the middle one when it is flat)."""
    # the parabola through (x0, g0), (0, g1), (x2, g2) in closed form
    x0, x2 = float(t[0] - t[1]), float(t[2] - t[1])
    g0, g1, g2 = float(g[0]), float(g[1]), float(g[2])
    den = x0 * x2 * (x0 - x2)
    if den == 0:
        return float(t[1])
    a = (x2 * (g0 - g1) - x0 * (g2 - g1)) / den
    b = (x0 * x0 * (g2 - g1) - x2 * x2 * (g0 - g1)) / den
    if not a < 0:
        return float(t[1])
    return float(t[1] + np.clip(-b / (2 * a), x0, x2))


def _tip_fit(x: np.ndarray, y: np.ndarray, jm: int) -> tuple[float, float]:
    """Best tip of ``y(x)`` near sample ``jm``: ``c − a (x0 − x)^p`` before it, ``c − b (x − x0)^p`` after.

    ``p`` is 1 (a corner, passed at speed) or 2 (a smooth reversal), the
    two sides' slopes free (a turn sharper on one side than the other);
    ``x0`` is searched on a fine grid between the samples either side of
    ``jm``.  The least-squares fit of each candidate is solved in closed
    form (the two sides' terms never overlap, so given ``c`` they
    decouple); of candidates that fit equally well (a corner between two
    samples fits the same anywhere between them) the one nearest the
    sample ``jm`` is taken.

    Returns
    -------
    x0 : float
    rms : float
        Root-mean-square residual of that fit.
    """
    lo = x[max(jm - 1, 0)]
    hi = x[min(jm + 1, x.shape[0] - 1)]
    x0 = np.linspace(lo, hi, 41)
    best = (float(x[jm]), np.inf)
    n = x.shape[0]
    ul = np.maximum(x0[:, None] - x[None, :], 0.0)  # (41, n)
    ur = np.maximum(x[None, :] - x0[:, None], 0.0)
    yc = y - float(np.mean(y))  # (the fit is the same about any level; centred, its sums do not cancel)
    for p in (1, 2):
        L = ul if p == 1 else ul * ul
        R = ur if p == 1 else ur * ur
        Sl, Sr = L.sum(axis=1), R.sum(axis=1)
        Sll, Srr = np.einsum("kn,kn->k", L, L), np.einsum("kn,kn->k", R, R)
        Sly, Sry = L @ yc, R @ yc
        wl = np.divide(Sl, Sll, out=np.zeros_like(Sl), where=Sll > 0)
        wr = np.divide(Sr, Srr, out=np.zeros_like(Sr), where=Srr > 0)
        c = (-wl * Sly - wr * Sry) / np.maximum(n - wl * Sl - wr * Sr, 1e-300)
        a = np.divide(c * Sl - Sly, Sll, out=np.zeros_like(Sl), where=Sll > 0)
        b = np.divide(c * Sr - Sry, Srr, out=np.zeros_like(Sr), where=Srr > 0)
        res = c[:, None] - a[:, None] * L - b[:, None] * R - yc
        rms = np.sqrt(np.einsum("kn,kn->k", res, res) / n)
        rms = np.where((a >= 0) & (b >= 0), rms, np.inf)
        r_min = float(rms.min())
        if not np.isfinite(r_min):
            continue
        tied = np.nonzero(rms <= r_min * (1.0 + 1e-9) + 1e-300)[0]
        k = int(tied[np.argmin(np.abs(x0[tied] - x[jm]))])
        if rms[k] < best[1]:
            best = (float(x0[k]), float(rms[k]))
    return best


def _peak_time(tt: np.ndarray, g: np.ndarray, level: float, size: float, brief: float = 0.025,
               quantum: float = 0.0) -> float:
    """Time of the peak of ``g`` (samples at ``tt``): its vertex if sharp, else the middle of its plateau.

    A peak that the tip model of :func:`_tip_fit` fits to within 5 % of
    ``level`` over its top 2 px, and that the pen passes within ``brief``
    seconds (no dwell), is read at that model's tip.  Otherwise the plateau
    is the run of samples within the local shake of the peak (3 sigmas of a
    parabola's residual over the run within ``level`` of it, and as much
    either side; at most ``level``): a short plateau is read at the vertex
    of the parabola through its three highest samples, a shaky dwell's at
    the middle of the run.  On a take seen without noise (the top's
    sampling noise, from third differences, far below ``level``: see
    :func:`_quiet_level`) a dwell is seven or more top samples that agree
    to within that noise, read at their middle (there the pen stands
    still; the run within ``level`` leans to the side it approached or
    left more slowly), and a turn that does not stand still is read at
    its fitted tip however long it lingers near it.  On a device that reports
    whole steps (``quantum``, pixels: :func:`retime.follow_raw.device_step`),
    a still dwell is first looked for among the top samples within a step of
    the peak, steps under half of one merged (:func:`still_tolerance`).
    """
    jm = int(np.argmax(g))
    if quantum > 0:
        # (a step sideways at a turn oblique to the pixels' rows moves the depth by a fraction of a step; the
        # samples within the level of the top are then only the part of the dwell before or after it)
        q0, q1 = _run_above(g, jm, g[jm] - min(max(level, quantum), 2.0))
        quiet_q = _quiet_level(g[q0 : q1 + 1], level, size)
        t_q = None if quiet_q is None else _still_middle(tt, g, jm, g[q0 : q1 + 1], quiet_q, max(level, quantum))
        if t_q is not None:
            return t_q
    left, right = _run_above(g, jm, g[jm] - level)
    w = max(right - left, 2)
    a0, a1 = max(0, left - w), min(g.shape[0] - 1, right + w)
    lev = g[jm] - level
    # a clean tip (a corner or a reversal, faster on one side than the other): its own model fits the top of
    # it to a small fraction of the level, and the middle of the run would lean to the slow side
    depth = min(level, 2.0)
    t0_, t1_ = _run_above(g, jm, g[jm] - depth)
    # a take seen without noise (the top's third differences, which a smooth stroke leaves near zero, far
    # below the level): a dwell there is the pen standing still, read at the middle of its still samples
    # (the run within the level leans to the side it left or approached more slowly); a slow turn that
    # does not stand still is read at its tip, however long it lingers near it
    quiet = _quiet_level(g[t0_ : t1_ + 1], level, size)
    if quiet is not None:
        t_s = _still_middle(tt, g, jm, g[t0_ : t1_ + 1], quiet, level)
        if t_s is not None:
            return t_s
    elif t1_ - t0_ < 6 and level < 2.0:
        # (a take so steady that its level is a small fraction of a pixel, a path traced exactly: the top
        # within the level is too few samples to judge their noise or fit a tip to; it is then the eleven
        # highest samples about the top, and no dwell, which needs seven within a tenth of the level)
        depth = min(top_depth(g, jm, 11), 2.0)
        w0, w1 = _run_above(g, jm, g[jm] - depth)
        quiet = _quiet_level(g[w0 : w1 + 1], level, size)
        if quiet is not None:
            t0_, t1_ = w0, w1
    b0, b1 = max(0, t0_ - 2), min(g.shape[0] - 1, t1_ + 2)
    # (fewer samples than that: a fit of the noise); and only where the pen did not linger, or on a quiet take:
    # a dwell is timed by its middle, however smooth (so no tip is fitted that could not be taken)
    if b1 - b0 >= 8 and 0 < jm < g.shape[0] - 1 and (tt[t1_] - tt[t0_] <= brief or quiet is not None):
        x_tip, rms_tip = _tip_fit(tt[b0 : b1 + 1] - tt[jm], g[b0 : b1 + 1], jm - b0)
        # (a slow turn of a noiseless take: its model must fit it to a hundredth of the level, which a
        # tremor's wobble about the top never does)
        if (rms_tip <= 0.05 * level and tt[t1_] - tt[t0_] <= brief) or (quiet is not None
                                                                        and rms_tip <= 0.01 * max(level, depth)):
            return float(tt[jm] + x_tip)
    if a1 - a0 >= 4:
        x = tt[a0 : a1 + 1] - tt[jm]
        y = g[a0 : a1 + 1]
        V = np.column_stack([x * x, x, np.ones_like(x)])
        coef = np.linalg.solve(V.T @ V + 1e-18 * np.eye(3), V.T @ y)
        shake = 3.0 * float(np.std(y - V @ coef))
        lev_q = min(level, max(shake, 1e-4 * size))
        left, right = _run_above(g, jm, g[jm] - lev_q)
        lev = g[jm] - lev_q
    if right - left <= 4 and 0 < jm < g.shape[0] - 1:
        return _vertex(tt[jm - 1 : jm + 2], g[jm - 1 : jm + 2])
    t0, t1 = _run_edges(tt, g, left, right, lev)
    return 0.5 * (t0 + t1)


def _still_middle(tt: np.ndarray, g: np.ndarray, jm: int, top: np.ndarray, quiet: float,
                  merge: float) -> float | None:
    """The middle of a noiseless dwell at ``g``'s top ``g[jm]``, seconds, or None where the pen did not stand still.

    ``top``: the run of samples about ``jm`` within some span of the top, whose noise ``quiet``
    (:func:`_quiet_level`) is far below the level; the still samples (within :func:`still_tolerance` at
    ``merge`` of the top) must be seven or more, with a sample either side of them.
    """
    still = still_tolerance(top, quiet, merge)
    l2, r2 = _run_above(g, jm, g[jm] - still)
    if r2 - l2 >= 6 and l2 > 0 and r2 < g.shape[0] - 1:
        return 0.5 * sum(_run_edges(tt, g, l2, r2, g[jm] - still))
    return None


def still_tolerance(top: np.ndarray, quiet: float, level: float) -> float:
    """How far below a noiseless turn's top (``top``: its samples within 2 px of it, pixels) the pen still rests.

    ``quiet`` (:func:`_quiet_level`), unless the top shows a device's steps: at most half as many distinct
    values as samples (a mouse's whole pixels).  Then a step sideways while the pen rests moves it by a fraction
    of a step across the turn's direction, and the still samples reach down through every distinct value
    within half ``level`` of the one above it: down to the first real step, plus ``quiet``.  (A mouse resting
    in a bounce's lowest row with a pixel's flicker sideways was read at the middle of the part before it.)
    """
    s = np.sort(top)[::-1]
    gaps = s[:-1] - s[1:]
    if 1 + np.count_nonzero(gaps > 1e-9) > 0.5 * s.shape[0]:
        return quiet
    big = np.nonzero(gaps > 0.5 * level)[0]
    end = s[big[0]] if big.size else s[-1]
    return float(s[0] - end) + quiet


def _run_edges(tt: np.ndarray, g: np.ndarray, left: int, right: int, lev: float) -> tuple[float, float]:
    """Times, seconds, at which ``g`` rises to ``lev`` into the run ``left..right`` and falls below it after.

    Interpolated between the samples either side of each edge; an edge at
    the first (last) sample is that sample's time.
    """
    t0 = tt[left] if left == 0 else tt[left - 1] + (lev - g[left - 1]) / (g[left] - g[left - 1]) * (
        tt[left] - tt[left - 1])
    t1 = tt[right] if right == g.shape[0] - 1 else tt[right] + (g[right] - lev) / (
        g[right] - g[right + 1]) * (tt[right + 1] - tt[right])
    return float(t0), float(t1)


def _quiet_level(g: np.ndarray, level: float, size: float) -> float | None:
    """:func:`difference_noise` of ``g`` from third differences, if far below ``level``; else None.

    The samples then show the pen itself, and a rest is the samples that
    agree to within this.  Needs seven samples.
    """
    if g.shape[0] < 7:
        return None
    eps = max(difference_noise(g, 3), 1e-12 * size)
    return eps if eps < 0.1 * level else None


def top_depth(g: np.ndarray, j: int, count: int) -> float:
    """How far below ``g[j]``, a top, its run of samples about ``j`` first holds ``count`` of them (all of ``g``'s
    if fewer): the smallest depth ``d`` at which :func:`_run_above` at ``g[j] - d`` does.  Units of ``g``."""
    left = right = j
    n = g.shape[0]
    while right - left + 1 < count and (left > 0 or right < n - 1):
        if right == n - 1 or (left > 0 and g[left - 1] >= g[right + 1]):
            left -= 1
        else:
            right += 1
    return float(g[j] - np.min(g[left : right + 1]))


def _run_above(g: np.ndarray, j: int, lev: float) -> tuple[int, int]:
    """The contiguous run of samples around ``j`` where ``g >= lev`` (inclusive bounds)."""
    above = g >= lev
    below_l = np.nonzero(~above[:j])[0]
    left = int(below_l[-1]) + 1 if below_l.size else 0
    below_r = np.nonzero(~above[j + 1 :])[0]
    right = j + int(below_r[0]) if below_r.size else g.shape[0] - 1
    return left, right


def follow_keys(
    motion: MotionPath,
    timing: TimingPath,
    aligned: np.ndarray,
    key_idx: np.ndarray,
    s_motion: np.ndarray,
    s_timing: np.ndarray,
    *,
    raw: np.ndarray | None = None,
    turns: np.ndarray | None = None,
    turn_angle: float = 50.0,
    level: float | None = None,
    quantum: float = 0.0,
    reach_rel: float = 0.01,
    turn_near_rel: float = 0.002,
    window_rel: float = 0.06,
    corner_angle: float = 100.0,
    order_slack: float = 0.05,
) -> KeyTimes:
    """Performance time of each key: when the pen passed (or turned at) the key's point.

    Parameters
    ----------
    motion : MotionPath
    timing : TimingPath
    aligned : ndarray, shape (n, 2)
        The take's positions (``timing.smooth``) mapped onto the motion
        path's screen by the correspondence's normalisation, pixels.
    key_idx : ndarray of int, shape (k,)
        Motion samples of the keys, increasing, none at either end of the
        path (the ends of the match are found by the correspondence).
    s_motion, s_timing : ndarray, shape (m,)
        The coarse map: motion arc positions (increasing) and the matched
        take arc positions (``timing.arc``, non-decreasing), pixels.
    raw : ndarray, shape (n, 2), optional
        The take's unsmoothed positions (``timing.screen``) under the same
        normalisation: turns are read on them, since smoothing moves the
        tip of a turn that is sharper on one side than the other.
    turns : ndarray, shape (n, 2), optional
        The raw positions turns are read on (default ``raw``): ``raw`` without a
        trembling hand's tremor (:func:`retime.anchors.tremor_free`).  Flicks
        and rests are read on ``raw`` itself, passes on ``aligned``.
    turn_angle : float
        Degrees: a key where the path's direction turns by more than this
        is a ``turn``, else a ``pass``.
    level : float, optional
        ``level`` of a turn, pixels (default :func:`jitter_level` of the
        aligned take: just above its jitter and tremor, so a clean take's
        turn is read at its very tip and a shaky one's dwell is centred).
    quantum : float
        The device's position step, pixels (:func:`retime.follow_raw.device_step`;
        0, the default, for a device that reports fractions): a noiseless
        dwell at a turn is looked for among the samples within a step of its
        top (see :func:`_peak_time`).
    reach_rel : float
        Arc over which the path's directions at a key are taken, fraction
        of the path's size (at most 0.45 of the arc to a neighbouring key).
    window_rel : float
        Least half-width of a key's search window on the take, fraction of
        the path's size (the window is otherwise half the way to each
        neighbouring key).
    corner_angle : float
        Degrees: keys closer together than ``reach_rel`` of the path's size
        whose directions over that reach turn by more than this (and
        ``turn_angle``) make one corner, turned at its sharpest key
        (:func:`_dense_corners`); the others are passes.
    order_slack : float
        Seconds: a reading that breaks the keys' order by more than this
        (:func:`out_of_order`: it is another pass of the key's line) gets
        confidence 0, and the arc-length mapping times the key instead.
    turn_near_rel : float
        A turn key whose path, within half the way to its neighbours, runs
        on past the key's point (in the direction of the turn) by more than
        this fraction of the path's size (at least 0.5 px) is not the tip
        of the turn: it is timed at the pen's closest approach to the point.
        So is a turn whose furthest reach into the corner is the first or
        last sample looked at, where the pen reaches as far just outside;
        one where the pen stays within ``level`` of that reach over every
        sample looked at and just outside them is timed by the coarse map.

    Returns
    -------
    KeyTimes
    """
    key_idx = np.asarray(key_idx, dtype=np.int64)
    k = key_idx.shape[0]
    size = max(motion.size, 1e-300)
    T_all, arc_t = timing.t, timing.arc
    n = T_all.shape[0]
    if k == 0:
        return KeyTimes(np.zeros(0), np.zeros(0), [], np.zeros(0))
    s_key = motion.arc[key_idx]
    sig = np.interp(s_key, s_motion, s_timing)
    # windows: half way to the neighbouring keys' predicted points on the take (the ends of the match beyond)
    sig_ext = np.concatenate([[s_timing[0]], sig, [s_timing[-1]]])
    # at least a few steps of the coarse map either side (it is no more precise than its own sampling), and
    # ``window_rel`` of the path's size: where the pen hesitates the map can be a few per cent off
    step = max(2.0 * float(s_timing[-1] - s_timing[0]) / max(s_timing.shape[0] - 1, 1), window_rel * size)
    lo_s = sig - np.maximum(0.5 * (sig - sig_ext[:-2]), step)
    hi_s = sig + np.maximum(0.5 * (sig_ext[2:] - sig), step)
    j_lo = np.clip(np.searchsorted(arc_t, lo_s, side="left") - 1, 0, n - 1)
    j_hi = np.clip(np.searchsorted(arc_t, hi_s, side="right"), 0, n - 1)
    s_ext, reach = _key_reach(motion, s_key, reach_rel)
    t_in, t_out = key_directions(motion, key_idx, reach)
    cos_turn = float(np.cos(np.deg2rad(turn_angle)))
    dense_turn, dense_side = _dense_corners(motion, key_idx, s_key, reach, reach_rel * size,
                                            min(cos_turn, float(np.cos(np.deg2rad(corner_angle)))))
    corner = _corner_of(dense_turn, dense_side)
    if level is None:
        level = jitter_level(timing.t, aligned if raw is None else raw, size)
    rt = (aligned if raw is None else raw) if turns is None else turns  # (what turns are read on)
    T, dist, kinds, todo = np.empty(k), np.empty(k), [PASS] * k, range(k)
    kernels = compiled(importlib.import_module, "retime.follow_kernels")  # (None without numba)
    if kernels is not None:  # every key in one compiled call, the loop's own arithmetic; a key it leaves is read below
        f = lambda v: np.ascontiguousarray(v, dtype=np.float64)  # noqa: E731
        i = lambda v: np.ascontiguousarray(v, dtype=np.int64)  # noqa: E731
        al = f(aligned)
        T, dist, turn, status = kernels.follow_loop(
            i(key_idx), i(j_lo), i(j_hi), f(t_in), f(t_out), f(motion.screen), f(motion.arc), al,
            f(rt), f(T_all), f(arc_t), f(sig), f(sig_ext), f(s_key), f(s_ext), f(s_motion),
            f(s_timing), cos_turn, float(level), float(size), float(turn_near_rel), dense_turn, dense_side, corner,
            float(quantum), float(reach_rel * size))
        kinds, todo = [TURN if t else PASS for t in turn], [int(q) for q in np.nonzero(status)[0]]
    # a dense corner's turn first: the passes beside it are read on its side of the take
    left = set(todo)
    for q in sorted(todo, key=lambda q: not dense_turn[q]):
        left.discard(q)
        a, b = int(j_lo[q]), int(j_hi[q])
        if b - a < 2:
            a, b = max(0, a - 1), min(n - 1, b + 1)
        P = motion.screen[key_idx[q]]
        X = aligned[a : b + 1]
        Xr = rt[a : b + 1]
        tt = T_all[a : b + 1]
        ti, to = t_in[q], t_out[q]
        moving_in, moving_out = bool(np.any(ti)), bool(np.any(to))
        if (moving_in and moving_out and float(ti @ to) < cos_turn and dense_side[q] == 0) or dense_turn[q]:
            kinds[q] = TURN
            d = unit(ti - to)
            # only half the way to the neighbouring keys, around the pen's closest approach (the wider window
            # that allows for the coarse map's error would reach the next turn, further along the same way)
            dd = np.linalg.norm(Xr - P, axis=1)
            sa = arc_t[a : b + 1]
            s_near = sa[int(np.argmin(dd))]
            keep = ((sa >= s_near - 0.5 * (sig[q] - sig_ext[q]) - 1e-9)
                    & (sa <= s_near + 0.5 * (sig_ext[q + 2] - sig[q]) + 1e-9))
            ks = np.nonzero(keep)[0]
            h0, h1 = int(ks[0]), int(ks[-1]) + 1
            if dense_turn[q]:
                # the corner of keys closer together than the pen's dwell: the dwell and its hook around the
                # turn, every sample within a few shakes of the key's point, count
                jn = int(np.argmin(dd))
                r_dw = 3.0 * level
                # (a pen that comes no nearer than that but is, at its closest, no nearer the corner's inside than the
                # point has reached it: a steady hand's hook beside the point, further than its few shakes)
                if dd[jn] <= r_dw or float((Xr[jn] - P) @ d) >= 0.0:
                    # (and every sample further into the corner than the key's point, within the hand's scale:
                    # the pen's overshoot and hook there are its hand's turning, however little it shakes)
                    away = (dd > r_dw) & (((Xr - P) @ d < 0.0) | (dd > reach_rel * size))
                    out_lo = np.nonzero(away[:jn])[0]
                    out_hi = np.nonzero(away[jn:])[0]
                    h0 = min(h0, int(out_lo[-1]) + 1 if out_lo.size else 0)
                    h1 = max(h1, jn + int(out_hi[0]) if out_hi.size else len(dd))
            if h1 - h0 < 5:
                h0, h1 = max(0, h0 - 2), min(len(tt), h1 + 2)
            th, Xh = tt[h0:h1], Xr[h0:h1]
            g = (Xh - P) @ d
            # is the key the tip of the path there?  (a corner the path runs on past, in that direction, is
            # not: the pen's closest approach to the key's point times it instead)
            i_lo = int(np.searchsorted(motion.arc, s_key[q] - 0.5 * (s_key[q] - s_ext[q]), side="left"))
            i_hi = int(np.searchsorted(motion.arc, s_key[q] + 0.5 * (s_ext[q + 2] - s_key[q]), side="right"))
            gm = (motion.screen[i_lo : max(i_hi, i_lo + 1)] - P) @ d
            past = float(np.max(gm))
            # (nor is a peak at the edge of the samples looked at, where the pen reaches as far just outside; and
            # where the pen stays within the shake of its furthest reach over all of them and just outside, the
            # window, not the pen, would place the turn: the coarse map times it)
            jg, full, tol = int(np.argmax(g)), rt, 1e-9 * size
            g_l = ((full[a + h0 - 1 : a + h0] - P) @ d)[0] if a + h0 > 0 else -np.inf
            g_r = ((full[a + h1 : a + h1 + 1] - P) @ d)[0] if a + h1 < n else -np.inf
            edge = (jg == 0 and g_l >= g[0] - tol) or (jg == h1 - h0 - 1 and g_r >= g[jg] - tol)
            # (nor where the pen runs through the key's point, within its shake, on one side of its turn only, and
            # turns further from it than four shakes: the path turns beside its key, as the pen does; its samples
            # either side of that pass nearer the point than half the turn's distance, so the pass is resolved)
            jc, d_tip = int(np.argmin(dd[h0:h1])), float(dd[h0 + jg])
            other = dd[h0 : h0 + jg] if jc > jg else dd[h0 + jg + 1 : h1]
            through = (float(dd[h0 + jc]) <= level < 0.25 * d_tip
                       and (other.size == 0 or float(other.min()) > 0.5 * d_tip)
                       and float(dd[max(h0 + jc - 1, 0) : h0 + jc + 2].max()) <= 0.5 * d_tip)
            if _run_above(g, jg, g[jg] - level) == (0, h1 - h0 - 1) and min(g_l, g_r) >= g[jg] - level:
                T[q] = float(np.interp(sig[q], arc_t, T_all))
            elif past > max(turn_near_rel * size, 0.5) or edge or through:
                T[q] = _peak_time(th, -dd[h0:h1], level, size, quantum=quantum)
            else:
                T[q] = _peak_time(th, g, level, size, quantum=quantum)
                # the pen turns where the path does; a key a little beside the path's own tip (auto tangents
                # between unequal neighbours) is passed that much arc from it
                i_tip = i_lo + int(np.argmax(gm))
                ds = float(motion.arc[key_idx[q]] - motion.arc[i_tip])
                if ds != 0.0 and h1 - h0 >= 2:
                    sh = arc_t[a + h0 : a + h1]
                    rate = float(np.interp(s_key[q] + 0.5 * abs(ds), s_motion, s_timing)
                                 - np.interp(s_key[q] - 0.5 * abs(ds), s_motion, s_timing)) / abs(ds)
                    s_tip = float(np.interp(T[q], th, sh))
                    T[q] = float(np.interp(s_tip + rate * ds, sh, th))
        else:
            kinds[q] = PASS
            d = unit(ti + to) if (moving_in or moving_out) else np.zeros(2)
            cr = crossings((X - P) @ d, tt, 0.0, True) if np.any(d) else np.zeros(0)
            if cr.size > 1 and dense_side[q] != 0:
                # beside a dense corner: only crossings on this key's side of the corner's turn (when it has one)
                r = int(corner[q])
                if r >= 0 and r not in left:
                    side_ok = dense_side[q] * (cr - T[r]) >= 0
                    if np.any(side_ok):
                        cr = cr[side_ok]
            if cr.size:
                if cr.size > 1:
                    # several crossings: the pen dwelt or shivered at the key, or the window reaches another
                    # pass of the line: the crossings closest to the key's point (within the shake)
                    xc = interp_columns(cr, tt, [X[:, c] for c in range(X.shape[1])])
                    dc = np.linalg.norm(xc - P, axis=1)
                    cr = cr[dc <= dc.min() + 2.0 * level]
                    if cr.size > 1:
                        # one dwell only while the pen stays near the point between them; else separate passes,
                        # and the one nearest where the coarse map expects the key
                        dd = np.linalg.norm(X - P, axis=1)
                        k_a, k_b = np.searchsorted(tt, [cr[0], cr[-1]])
                        if float(dd[k_a : k_b + 1].max()) > max(4.0 * level, 0.005 * size):
                            t_exp = float(np.interp(sig[q], arc_t, T_all))
                            cr = cr[[int(np.argmin(np.abs(cr - t_exp)))]]
                # (a pass beside a dense corner's turn: on the way in, or out, of the dwell there)
                T[q] = cr[0] if dense_side[q] < 0 else cr[-1] if dense_side[q] > 0 else 0.5 * (cr[0] + cr[-1])
            else:  # no crossing in the window: the nearest point
                dd = np.linalg.norm(X - P, axis=1)
                T[q] = tt[int(np.argmin(dd))]
        xi = np.array([np.interp(T[q], tt, X[:, c]) for c in range(X.shape[1])])  # (the window holds T)
        dist[q] = float(np.linalg.norm(xi - P))
    is_pass = np.array([c == PASS for c in kinds], dtype=bool)  # (every other key is a turn)
    P_keys = motion.screen[key_idx]
    if raw is not None:
        raw_passes(T, dist, is_pass, raw, T_all, j_lo, j_hi, P_keys, t_in, t_out, level, smooth=aligned)
        sided_passes(T, dist, ~is_pass, aligned, raw, T_all, j_lo, j_hi, P_keys, t_in, t_out, level)
        rest_middles(T, dist, raw, T_all, j_lo, j_hi, P_keys, ~is_pass, unit(t_in - t_out))
    # the order along the take decides: a reading that breaks the order of the keys around it by more than
    # ``order_slack`` (another pass of its line, further along the take) is left to the arc-length mapping
    # between its neighbours, instead of carrying every key after it up to it through the running maximum
    drop = out_of_order(T, order_slack)
    # (a pass crossed beyond the centre of its bend, between dense keys: timed by arc between its neighbours)
    bent = bend_passes(T, is_pass, is_pass & (dense_side == 0), ~drop, aligned, T_all, P_keys, s_ext, t_in, t_out,
                       reach, reach_rel * size)
    if bent.any():
        xb = interp_columns(T[bent], T_all, (aligned[:, 0], aligned[:, 1]))
        dist[bent] = np.sqrt(np.sum((xb - P_keys[bent]) ** 2, axis=1))
    conf = 1.0 / (1.0 + (dist / (0.05 * size)) ** 2)
    conf[drop] = 0.0
    T = np.maximum.accumulate(np.where(drop, -np.inf, T))  # (the running maximum passes them by)
    lead = np.isneginf(T)  # (dropped keys before the first kept one: it is never dropped, being in the run)
    if lead.any():
        T[lead] = T[~lead].min()
    return KeyTimes(T, conf, kinds, dist)


def out_of_order(T: np.ndarray, slack: float) -> np.ndarray:
    """Readings that break the keys' order by more than ``slack`` (seconds), shape (k,) bool.

    A key outside the longest non-decreasing run (:func:`in_order`) whose
    reading lies more than ``slack`` after the next key of the run, or
    before the previous one.  ``T`` has shape (k,), seconds.
    """
    out = np.zeros(T.shape[0], dtype=bool)
    if T.shape[0] < 2 or float(np.max(np.maximum.accumulate(T) - T)) <= slack:
        return out  # (no reading lies more than ``slack`` after a later one: none can break the order by more)
    keep = in_order(T)
    kept = np.nonzero(keep)[0]
    for q in np.nonzero(~keep)[0].tolist():
        j = int(np.searchsorted(kept, q))
        late = T[q] - T[kept[j]] if j < kept.shape[0] else 0.0
        early = T[kept[j - 1]] - T[q] if j > 0 else 0.0
        out[q] = max(late, early) > slack
    return out


def in_order(T: np.ndarray) -> np.ndarray:
    """The readings of a longest non-decreasing run of keys (not necessarily adjacent), shape (k,) bool.

    Of several such runs, the one the patience method finds (each key kept
    in the run that ends earliest where it can).  ``T`` (shape (k,)) in any unit.
    """
    import bisect

    k = T.shape[0]
    keep = np.zeros(k, dtype=bool)
    if k == 0:
        return keep
    tails: list[float] = []  # the least last value of a run of each length
    tail_at: list[int] = []
    prev = np.full(k, -1, dtype=np.int64)
    for q, v in enumerate(T.tolist()):
        j = bisect.bisect_right(tails, v)
        if j == len(tails):
            tails.append(v)
            tail_at.append(q)
        else:
            tails[j] = v
            tail_at[j] = q
        prev[q] = tail_at[j - 1] if j > 0 else -1
    q = tail_at[-1]
    while q >= 0:
        keep[q] = True
        q = int(prev[q])
    return keep
