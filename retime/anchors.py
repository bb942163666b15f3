"""Anchors of a retiming (Terra & Metoyer 2007, §3.4, steps 3 and 4).

An *anchor* holds a span of old (animation) time to a span of performance
time: the two ends of the match, the user's pins, holds of the target
matched to the performer's dwells, keys followed on the pen
(:mod:`retime.follow`) and the correspondences.  Between anchors old time
maps to performance time by relative arc length (:func:`desired_times`).
:func:`build_anchors` makes them from a correspondence; the pipeline that
calls it is :mod:`retime.retime`.
"""

from __future__ import annotations

from bisect import bisect_left
from dataclasses import dataclass, replace
from operator import attrgetter

import numpy as np

from retime.correspondence import Correspondence, follows_keys
from retime.errors import RetimeError
from retime.interp import interp_columns
from retime.options import RetimeOptions
from retime.pairs import Pair
from retime.paths import MotionPath, TimingPath
from retime.pen_rest import PenOnPath, arrival_at_keys_rate, movement_stop_at

_EPS = 1e-7
# seconds: the least rest at the take's very end that times a final hold's arrival when the usual rest (0.12 s)
# is not there (:func:`_hold_anchors`; the dwell radius, crossed well before the pen stops, is the fallback)
SHORT_END_REST = 0.06


@dataclass
class Anchor:
    """A span of old time held to a span of performance time.

    ``t0 == t1`` and ``T0 == T1`` for a point correspondence; a hold is a
    span ``[t0, t1]`` of old time matched to a dwell ``[T0, T1]``.
    Times in seconds (performance time from its first sample).
    """

    t0: float
    t1: float
    T0: float
    T1: float
    kind: str
    note: str = ""


def _interp(x: np.ndarray | float, xp: np.ndarray, fp: np.ndarray) -> np.ndarray:
    return np.interp(np.atleast_1d(np.asarray(x, dtype=np.float64)), xp, fp)


_old_start = attrgetter("t0")  # an anchor's old start time (the order anchors are kept in)


def _insert(anchors: list[Anchor], a: Anchor, gap: float) -> bool:
    """Insert ``a`` keeping anchors ordered and apart in old and new time; False if it conflicts."""
    k = bisect_left(anchors, a.t0, key=_old_start)  # anchors are kept in order of old time
    prev = anchors[k - 1] if k > 0 else None
    nxt = anchors[k] if k < len(anchors) else None
    if prev is not None and not (a.t0 > prev.t1 and a.T0 >= prev.T1 + gap):
        return False
    if nxt is not None and not (a.t1 < nxt.t0 and a.T1 + gap <= nxt.T0):
        return False
    anchors.insert(k, a)
    return True


def _arc_map(q: np.ndarray, a: Anchor, b: Anchor, motion: MotionPath, timing: TimingPath) -> np.ndarray:
    """New times of old times ``q`` strictly between anchors ``a`` and ``b`` by relative arc length."""
    span_old = b.t0 - a.t1
    frac_t = (q - a.t1) / span_old
    sa, sb = _interp([a.t1, b.t0], motion.t, motion.arc)
    if sb - sa <= _EPS * max(motion.arc[-1], 1e-300):
        u = frac_t
    else:
        u = (_interp(q, motion.t, motion.arc) - sa) / (sb - sa)
        u = (1 - _EPS) * u + _EPS * frac_t
    span_new = b.T0 - a.T1
    sig_a, sig_b = _interp([a.T1, b.T0], timing.t, timing.arc)
    if sig_b - sig_a <= _EPS * max(timing.arc[-1], 1e-300):
        return a.T1 + u * span_new
    i0 = int(np.searchsorted(timing.t, a.T1, side="right"))
    i1 = int(np.searchsorted(timing.t, b.T0, side="left"))
    Ts = np.concatenate([[a.T1], timing.t[i0:i1], [b.T0]])
    ss = np.concatenate([[sig_a], timing.arc[i0:i1], [sig_b]])
    g = (ss - sig_a) / (sig_b - sig_a)
    g = (1 - _EPS) * g + _EPS * (Ts - a.T1) / span_new
    return np.interp(u, g, Ts)


def desired_times(q: np.ndarray, anchors: list[Anchor], motion: MotionPath, timing: TimingPath) -> np.ndarray:
    """Performance times (from its first sample) of old times ``q`` under the anchors.

    Inside an anchor's span old time maps linearly onto its performance
    span; between two anchors by relative arc length (:func:`_arc_map`);
    before the first and after the last with slope 1.

    Parameters
    ----------
    q : ndarray, shape (m,)
        Old animation times, seconds, within the motion path's range.
    anchors : list of Anchor
        In order of old time, apart (each ends before the next begins), as
        :func:`build_anchors` makes them.

    Returns
    -------
    ndarray, shape (m,)
        Seconds of performance time (NaN for a NaN ``q``).
    """
    q = np.asarray(q, dtype=np.float64)
    t0 = np.array([a.t0 for a in anchors], dtype=np.float64)
    t1 = np.array([a.t1 for a in anchors], dtype=np.float64)
    if q.ndim != 1 or not (np.all(t0 <= t1) and np.all(t1[:-1] < t0[1:])):
        return _desired_times_loop(q, anchors, motion, timing)
    T0 = np.array([a.T0 for a in anchors], dtype=np.float64)
    T1 = np.array([a.T1 for a in anchors], dtype=np.float64)
    out = np.full(q.shape, np.nan)
    # the anchor at or before each time; each time is inside it, in the gap after it, or before the first
    j = np.searchsorted(t0, q, side="right") - 1
    jc = np.maximum(j, 0)
    inside = (j >= 0) & (q <= t1[jc])
    if np.any(inside):
        ji, qi = j[inside], q[inside]
        span = t1[ji] - t0[ji]
        with np.errstate(divide="ignore", invalid="ignore"):
            lin = T0[ji] + (qi - t0[ji]) / span * (T1[ji] - T0[ji])
        out[inside] = np.where(span == 0, T0[ji], lin)
    last = len(anchors) - 1
    between = (j >= 0) & (j < last) & (q > t1[jc])
    if np.any(between):
        out[between] = _arc_map_gaps(q[between], j[between], t0, t1, T0, T1, motion, timing)
    before = q < t0[0]
    out[before] = T0[0] + (q[before] - t0[0])
    after = q > t1[last]
    out[after] = T1[last] + (q[after] - t1[last])
    return out


def _arc_map_gaps(q: np.ndarray, g: np.ndarray, t0: np.ndarray, t1: np.ndarray, T0: np.ndarray, T1: np.ndarray,
                  motion: MotionPath, timing: TimingPath) -> np.ndarray:
    """:func:`_arc_map` for times ``q`` (shape (m,)) each in the gap after anchor ``g`` (shape (m,)), all at once.

    ``t0, t1, T0, T1`` are the anchors' spans, shape (A,), seconds.  The
    same arithmetic as :func:`_arc_map`, element by element, so the same
    values: only the per-gap interpolation through the take stays a loop
    (one ``np.interp`` per gap).
    """
    a_t1, b_t0 = t1[g], t0[g + 1]
    a_T1, b_T0 = T1[g], T0[g + 1]
    frac_t = (q - a_t1) / (b_t0 - a_t1)
    # arc length of the motion path at the gaps' ends and at the times
    gaps = np.unique(g)
    s_end = np.interp(t1[gaps], motion.t, motion.arc)
    s_start = np.interp(t0[gaps + 1], motion.t, motion.arc)
    k = np.searchsorted(gaps, g)
    sa, sb = s_end[k], s_start[k]
    u = frac_t.copy()
    moves = ~(sb - sa <= _EPS * max(motion.arc[-1], 1e-300))
    if np.any(moves):
        um = (np.interp(q[moves], motion.t, motion.arc) - sa[moves]) / (sb[moves] - sa[moves])
        u[moves] = (1 - _EPS) * um + _EPS * frac_t[moves]
    span_new = b_T0 - a_T1
    sig_a_g = np.interp(T1[gaps], timing.t, timing.arc)
    sig_b_g = np.interp(T0[gaps + 1], timing.t, timing.arc)
    out = a_T1 + u * span_new
    run = np.nonzero(~(sig_b_g - sig_a_g <= _EPS * max(timing.arc[-1], 1e-300)))[0]
    if run.size == 0:
        return out
    # the take between each gap's ends: [its start, the samples strictly inside, its end], laid end to end
    gr = gaps[run]
    aT1, bT0 = T1[gr], T0[gr + 1]
    sig_a, sig_b = sig_a_g[run], sig_b_g[run]
    i0 = np.searchsorted(timing.t, aT1, side="right")
    i1 = np.searchsorted(timing.t, bT0, side="left")
    lengths = np.maximum(i1 - i0, 0) + 2
    first = np.concatenate([[0], np.cumsum(lengths)[:-1]])
    last = first + lengths - 1
    gid = np.repeat(np.arange(run.size), lengths)
    src = np.clip(np.arange(gid.size) - first[gid] + (i0 - 1)[gid], 0, len(timing.t) - 1)
    Ts, ss = timing.t[src], timing.arc[src]
    Ts[first], Ts[last] = aT1, bT0
    ss[first], ss[last] = sig_a, sig_b
    ra, rT = sig_a[gid], aT1[gid]
    gg = (ss - ra) / ((sig_b - sig_a)[gid])
    gg = (1 - _EPS) * gg + _EPS * (Ts - rT) / ((bT0 - aT1)[gid])
    # the times of each gap, grouped
    order = np.argsort(g, kind="stable")
    bounds = np.searchsorted(g[order], gaps, side="left").tolist() + [len(g)]
    first_l, last_l = first.tolist(), (last + 1).tolist()
    for n, r in enumerate(run.tolist()):
        at = order[bounds[r] : bounds[r + 1]]
        lo, hi = first_l[n], last_l[n]
        out[at] = np.interp(u[at], gg[lo:hi], Ts[lo:hi])
    return out


def _desired_times_loop(q: np.ndarray, anchors: list[Anchor], motion: MotionPath, timing: TimingPath) -> np.ndarray:
    """:func:`desired_times` anchor by anchor, for anchors out of order or overlapping (later ones win)."""
    out = np.full(q.shape, np.nan)
    for a in anchors:
        m = (q >= a.t0) & (q <= a.t1)
        if np.any(m):
            out[m] = a.T0 if a.t1 == a.t0 else a.T0 + (q[m] - a.t0) / (a.t1 - a.t0) * (a.T1 - a.T0)
    for a, b in zip(anchors[:-1], anchors[1:]):
        m = (q > a.t1) & (q < b.t0)
        if np.any(m):
            out[m] = _arc_map(q[m], a, b, motion, timing)
    out[q < anchors[0].t0] = anchors[0].T0 + (q[q < anchors[0].t0] - anchors[0].t0)
    out[q > anchors[-1].t1] = anchors[-1].T1 + (q[q > anchors[-1].t1] - anchors[-1].t1)
    return out


def follow_anchors(
    motion: MotionPath,
    timing: TimingPath,
    corr: Correspondence,
    knot_times: np.ndarray,
    min_confidence: float = 0.2,
    pen: tuple[np.ndarray, float] | None = None,
    notes: list[str] | None = None,
) -> list[Anchor]:
    """Point anchors at the keys, timed when the pen passed each key's point (:mod:`retime.follow`).

    Used for a 2-D take matched by a method with
    :attr:`retime.correspondence.Method.follows_keys` (``auto``); the paper's methods keep their arc-length mapping
    between features.  Keys at either end of the path or on a hold are
    left to the end and hold anchors; a key the pen passed far from (less
    than ``min_confidence``) is left to the arc-length mapping.

    Parameters
    ----------
    knot_times : ndarray, shape (k,)
        Old key times that are free knots of the warp, seconds; those that
        are not samples of ``motion`` are ignored.
    pen : (ndarray, float), optional
        The take's raw positions on the motion path's screen, shape (n, 2),
        pixels, and their shake, pixels (:func:`pen_frame`), when the caller
        has them.
    notes : list of str, optional
        Where to say that the take trembles, and how its turns and slow
        passes were read (:func:`tremor_free`, :func:`slow_blend`).

    Returns
    -------
    list of Anchor
        Kind ``"key"``, in order.
    """
    from retime.contour import Similarity
    from retime.follow import follow_keys
    from retime.follow_raw import device_step

    tr = corr.transform
    if not follows_keys(corr.method) or not isinstance(tr, Similarity) or timing.world is not None:
        return []
    t_m = motion.t
    n = t_m.shape[0]
    kt = np.asarray(knot_times, dtype=np.float64)
    idx = np.minimum(np.searchsorted(t_m, kt), n - 1)
    exact = np.abs(t_m[idx] - kt) <= 1e-9 * max(float(t_m[-1] - t_m[0]), 1e-300)
    idx = idx[exact & (idx > 0) & (idx < n - 1)]
    if idx.size:
        idx = idx[~motion.hold_mask()[idx]]
    if idx.size == 0:
        return []
    if corr.dense is not None:
        s_m, s_t = corr.dense
    else:
        s_m = motion.arc[[p.motion for p in corr.pairs]]
        s_t = timing.arc[[p.timing for p in corr.pairs]]
    s_t = np.maximum.accumulate(np.asarray(s_t, dtype=np.float64))
    first, last = corr.pairs[0].timing, corr.pairs[-1].timing
    # keep the search inside the matched part of the take
    s_t = np.clip(s_t, timing.arc[first], timing.arc[last])
    raw, level = pen if pen is not None else pen_frame(motion, timing, corr)
    quantum = device_step(timing.screen, raw)
    aligned, turns = tr(timing.smooth), None
    # (a device that reports whole steps: its turns are read on the steps, which a smoothing would blur)
    if raw is not None and quantum == 0:
        free, tremor, sigma = tremor_free(motion, timing, corr, raw)
        if sigma > 0:
            # a trembling hand's turns are read on the take without its tremor, and so are its passes where it
            # moves slowly enough for the tremor to move its crossings (its flicks and rests on the raw samples)
            turns, aligned = free, slow_blend(timing.t, aligned, free, tremor)
            if notes is not None:
                notes.append(f"the take trembles by {tremor:.2f} px at 8-12 Hz: its turns, and its passes where "
                             f"it moves slowly, were read on it smoothed over {1000.0 * sigma:.0f} ms")
    kts = follow_keys(motion, timing, aligned, idx, np.asarray(s_m, dtype=np.float64), s_t,
                      raw=raw, turns=turns, level=level, quantum=quantum)
    T0, T1 = float(timing.t[first]), float(timing.t[last])
    out = []
    for t, T, c in zip(t_m[idx].tolist(), kts.T.tolist(), kts.confidence.tolist()):  # (Python floats, as float() gave)
        if c >= min_confidence and T0 < T < T1:
            out.append(Anchor(t, t, T, T, "key"))
    return out


def pen_frame(motion: MotionPath, timing: TimingPath, corr: Correspondence) -> tuple[np.ndarray | None, float]:
    """The take's raw positions on the motion path's screen and how much the pen shakes there.

    Returns
    -------
    X : ndarray, shape (n, 2), or None
        ``timing.screen`` under the correspondence's normalisation, pixels (None for a 3-D take).
    noise : float
        :func:`retime.shake.jitter_level` of ``X``, pixels (0 without ``X``), at most
        :func:`retime.shake.stray_level` from the path points the dense match pairs its samples with.
    """
    from retime.contour import Similarity
    from retime.shake import jitter_level, stray_level

    if timing.world is not None:
        return None, 0.0
    tr = corr.transform
    X = tr(timing.screen) if isinstance(tr, Similarity) else timing.screen
    level = jitter_level(timing.t, X, max(motion.size, 1e-300))
    matched = _matched_points(motion, timing, corr)
    if matched is not None:  # (a path traced exactly does not shake)
        level = min(level, stray_level(X, matched[1], max(motion.size, 1e-300)))
    return X, level


def _matched_points(motion: MotionPath, timing: TimingPath,
                    corr: Correspondence) -> tuple[np.ndarray, np.ndarray] | None:
    """The motion arc (n,), pixels, and screen point (n, 2) the dense match pairs each take sample with, or None."""
    if corr.dense is None or motion.screen.shape[0] < 2:
        return None
    s = np.interp(timing.arc, np.maximum.accumulate(np.asarray(corr.dense[1], float)), corr.dense[0])
    return s, interp_columns(s, motion.arc, (motion.screen[:, 0], motion.screen[:, 1]))


def tremor_free(motion: MotionPath, timing: TimingPath, corr: Correspondence,
                X: np.ndarray) -> tuple[np.ndarray, float, float]:
    """``X`` (the take's raw positions on the path's screen, (n, 2), pixels) without a trembling hand's tremor.

    The tremor (:func:`retime.shake.tremor_level`) is read on the pen's way
    across the path: its offset from the points the dense match pairs its
    samples with, along the path's normal there (the stroke's own shape is
    not in it).  Where it shows, ``X`` smoothed by the least Gaussian that
    leaves :data:`retime.shake.TREMOR_LEFT` of it (:func:`retime.shake.tremor_sigma`):
    a turn read on the raw take is otherwise read on the tremor's wobble
    about its top (the simulated sloppy hand's 0.5 px: its turns 0.19 frame
    off on average and up to 1.3, against 0.06 and 0.31 so smoothed).
    ``X`` itself where none shows, or without a dense match.

    Returns
    -------
    X : ndarray, shape (n, 2)
        The positions so smoothed, or ``X`` itself.
    tremor : float
        The tremor's RMS across the path, pixels (0: none seen).
    sigma : float
        The smoothing, seconds (0: none).
    """
    from retime.contour import row_norms
    from retime.quantiles import median
    from retime.shake import tremor_level, tremor_sigma
    from retime.smooth import gaussian_rows

    matched = _matched_points(motion, timing, corr)
    if matched is None or X.shape[0] < 8:
        return X, 0.0, 0.0
    s, P = matched
    au, px, py = motion.distinct_arc()
    # (the path's direction at each matched point, over a pixel of arc either way)
    d = interp_columns(s + 1.0, au, (px, py)) - interp_columns(s - 1.0, au, (px, py))
    norm = row_norms(d)
    ok = norm > 0
    e = X - P
    off = np.where(ok, (e[:, 1] * d[:, 0] - e[:, 0] * d[:, 1]) / np.where(ok, norm, 1.0), 0.0)
    dt = median(np.diff(timing.t))
    tremor = tremor_level(timing.t, off, dt)
    sigma = tremor_sigma(tremor)
    if sigma <= 0:
        return X, tremor, 0.0
    return gaussian_rows(np.ascontiguousarray(X, dtype=np.float64), sigma / dt), tremor, sigma


#: a pass is read on the take without its tremor where the tremor moves the pen's crossing of its line by more
#: than this, seconds (fully from twice as much): the smoothing's own bias on a pass, over curves and changes of
#: speed (every pass of the simulated sloppy hand so read: loops, spirals and letters 0.7-1.4 ms further off)
SLOW_PASS = 0.002


def slow_blend(t: np.ndarray, aligned: np.ndarray, free: np.ndarray, tremor: float) -> np.ndarray:
    """The take passes are read on: ``free`` where the pen moves slowly for its tremor, else ``aligned``.

    A tremor of ``tremor`` pixels moves the pen's crossing of a key's line by
    about ``tremor / v`` seconds at speed ``v``: on a hand slowing into a turn
    over baked keys, far more than the tremor-free take's smoothing moves it.
    The weight of ``free`` (the take without its tremor, :func:`tremor_free`)
    rises from 0 where that is :data:`SLOW_PASS` to 1 at twice it, smoothed
    over 20 ms; ``aligned`` (``timing.smooth`` on the path's screen) elsewhere.

    Parameters
    ----------
    t : ndarray, shape (n,)
        Sample times, seconds.
    aligned, free : ndarray, shape (n, 2)
        The take lightly smoothed, and without its tremor, pixels.
    tremor : float
        RMS of the tremor, pixels.

    Returns
    -------
    ndarray, shape (n, 2), pixels
    """
    from retime.contour import row_norms
    from retime.quantiles import median
    from retime.smooth import gaussian_rows

    dt = median(np.diff(t))
    speed = row_norms(np.gradient(free, axis=0)) / dt
    w = np.clip(tremor / np.maximum(speed, 1e-300) / SLOW_PASS - 1.0, 0.0, 1.0)
    w = gaussian_rows(w[:, None], 0.02 / dt)[:, 0]
    return aligned + w[:, None] * (free - aligned)


def pairs_on_keys(motion: MotionPath, timing: TimingPath, corr: Correspondence, keys: list[Anchor]) -> None:
    """Move the correspondences that sit on keys to the take sample nearest each key's followed time.

    So the numbers a user sees on the take are where the keys' times come
    from (to within half a sample); pinned pairs and the ends stay.  A pair
    moves only where it stays strictly between its neighbours (the one
    before as already moved).
    """
    pairs = corr.pairs
    if len(pairs) < 3 or not keys:
        return
    at = {float(a.t0): a.T0 for a in keys}
    t_pair = motion.t[np.array([p.motion for p in pairs[1:-1]], dtype=np.intp)].tolist()
    cand = [k for k, tp in enumerate(t_pair, start=1) if tp in at and not pairs[k].pinned]
    if not cand:
        return
    T = np.array([at[t_pair[k - 1]] for k in cand], dtype=np.float64)
    # the take sample nearest each followed time (the later one on a tie), all at once
    n = len(timing.t)
    j = np.minimum(np.maximum(np.searchsorted(timing.t, T), 1), n - 1)
    j = np.where(np.abs(timing.t[j] - T) <= np.abs(timing.t[j - 1] - T), j, j - 1).tolist()
    for k, jk in zip(cand, j):
        if pairs[k - 1].timing < jk < pairs[k + 1].timing:
            p = pairs[k]
            pairs[k] = Pair(p.motion, jk, p.kind, p.confidence, p.pinned)  # (dataclasses.replace, without its cost)


def build_anchors(
    motion: MotionPath,
    timing: TimingPath,
    corr: Correspondence,
    opts: RetimeOptions,
    notes: list[str],
    keys: list[Anchor] | None = None,
    pen: tuple[np.ndarray | None, float] | None = None,
) -> list[Anchor]:
    """Anchors from the ends, pins, holds matched to dwells, keys and correspondences (in that priority).

    Four steps: the anchors the correspondence gives (:func:`_match_anchors`),
    the target's holds matched to the performer's dwells (:func:`_hold_anchors`),
    for a method that follows keys on the pen the ends moved to where the
    pen leaves the start and comes to rest (:func:`_ends_on_pen`), and all of
    them put in order, the higher priority first (:func:`_in_order`).

    ``keys`` are point anchors at key times (:func:`follow_anchors`);
    ``pen`` is :func:`pen_frame` of the take when the caller has it.
    """
    gap = opts.min_key_gap
    ends, pins, feats = _match_anchors(motion, timing, corr, opts, gap)
    # provisional anchors (without holds) to know where each hold should fall in the performance
    prov = list(ends)
    for a in pins + feats:
        _insert(prov, a, gap)
    X, noise = pen if pen is not None else pen_frame(motion, timing, corr)
    take = PenOnPath(motion, timing, X, noise, prov)
    j_first, j_last = corr.pairs[0].timing, corr.pairs[-1].timing
    holds = _hold_anchors(take, opts, ends, j_first, j_last, gap, notes, keys or [])
    if follows_keys(corr.method) and X is not None:
        # (the pins among the inner anchors: an end read on the pen stays outside them, as the user put them)
        _ends_on_pen(take, ends, holds, (keys or []) + feats + pins, j_first, j_last, gap,
                     (corr.pairs[0].pinned, corr.pairs[-1].pinned))
    return _in_order(ends, holds, pins, keys or [], feats, gap, notes)


def _match_anchors(motion: MotionPath, timing: TimingPath, corr: Correspondence, opts: RetimeOptions,
                   gap: float) -> tuple[list[Anchor], list[Anchor], list[Anchor]]:
    """The ends of the match, the pins (the correspondence's and ``opts.pins``) and the other correspondences."""
    t_m, T_p = motion.t, timing.t
    # the ends of the match: the motion path's ends, and wherever the method put them on the take
    # (a method may cut overshoot off the take's ends)
    first, last = corr.pairs[0], corr.pairs[-1]
    if first.motion != 0 or last.motion != len(t_m) - 1:
        raise RetimeError("a correspondence must match both ends of the motion path")
    ends = [
        Anchor(float(t_m[0]), float(t_m[0]), float(T_p[first.timing]), float(T_p[first.timing]), "start"),
        Anchor(float(t_m[-1]), float(t_m[-1]), float(T_p[last.timing]), float(T_p[last.timing]), "end"),
    ]
    if ends[1].T0 - ends[0].T0 < gap:
        raise RetimeError("the matched part of the performance is shorter than the least key spacing")
    inner = corr.pairs[1:-1]
    # (the pairs' times gathered at once, as Python floats: float() of each sample, without numpy's per-item cost)
    t_in = t_m[np.array([p.motion for p in inner], dtype=np.intp)].tolist()
    T_in = T_p[np.array([p.timing for p in inner], dtype=np.intp)].tolist()
    points = [Anchor(a, a, b, b, "pin" if p.pinned else "feature") for p, a, b in zip(inner, t_in, T_in)]
    pins = [a for a in points if a.kind == "pin"]
    feats = [a for a in points if a.kind != "pin"]
    for t_old, t_new in opts.pins:
        pins.append(Anchor(float(t_old), float(t_old), float(t_new), float(t_new), "pin"))
    return ends, pins, feats


def _hold_anchors(take: PenOnPath, opts: RetimeOptions, ends: list[Anchor], j_first: int, j_last: int,
                  gap: float, notes: list[str], keys: list[Anchor] | None = None) -> list[Anchor]:
    """Each hold of the target (it stands still) matched to the performer's dwell nearest where it is expected.

    A hold spans the dwell from when the pen came to rest to when it left
    (read on the pen's motion where it can be, else the dwell's radius); a
    hold without a dwell gets the least key gap, with a note.
    """
    motion, timing = take.motion, take.timing
    t_m, T_p = motion.t, timing.t
    radius = opts.dwell_radius if opts.dwell_radius is not None else max(3.0, 0.015 * motion.size)
    motion_holds = motion.holds()
    dwells = timing.dwells(radius, opts.dwell_min) if motion_holds else []
    holds = []
    for i0, i1 in motion_holds:
        ta, tb = float(t_m[i0]), float(t_m[i1])
        if tb - ta <= 0:
            continue
        Tex = float(desired_times(np.array([ta]), take.prov, motion, timing)[0])
        sig = float(_interp(Tex, T_p, timing.arc)[0])
        # the dwell nearest the expected point of the performance
        best = None
        for j0, j1 in dwells:
            d_sig = max(0.0, timing.arc[j0] - sig, sig - timing.arc[j1])
            d_t = max(0.0, T_p[j0] - Tex, Tex - T_p[j1])
            if d_sig <= 2 * radius + 0.05 * timing.arc[-1]:
                score = d_sig + 1e-3 * d_t
                if best is None or score < best[0]:
                    best = (score, j0, j1)
        # the next / previous moving sample of the path beyond the hold (for the scale of the movement)
        i_next = min(i1 + max(1, (len(t_m) - 1 - i1) // 8), len(t_m) - 1)
        i_prev = max(i0 - max(1, i0 // 8), 0)
        if best is not None:
            j0, j1 = best[1], best[2]
            jm = (j0 + j1) // 2
            span_j = max(j1 - j0, 4)
            # when the pen actually came to rest and left, from its motion over the whole move into (out
            # of) the hold, from the neighbouring anchor on, not from a radius
            Tb, Ta = take.neighbour_T(ta, True), take.neighbour_T(tb, False)
            jb_move = int(np.searchsorted(T_p, Tb)) if Tb is not None else max(j0 - span_j, 0)
            ja_move = int(np.searchsorted(T_p, Ta)) if Ta is not None else min(j1 + span_j, len(T_p) - 1)
            # the pen rests at the dwell's middle, except where the dwell runs to an end of the take: a hold
            # that ends (starts) the animation is rested in to the take's last (from its first) sample, and
            # the middle of its radius can still be the slow approach
            j_rest_leave = j0 if i0 == 0 else jm
            j_rest_arrive = j1 if i1 == len(t_m) - 1 else jm
            T_leave = take.refine(float(T_p[j1]), i1, j_rest_leave, ja_move, False, i_next)
            if keys and i0 > 0:
                e = movement_stop_at(take, tb, keys + [ends[1]], False)
                if e is not None:
                    T_leave = e
            e = take.edge(i0, j_rest_arrive, jb_move, True, i_prev)
            if e is None and i1 == len(t_m) - 1:
                # a take that ends soon after the pen came to rest (the pen lifted 70 ms after it stopped): a
                # shorter rest, at the take's end, still shows the arrival, where the radius is crossed early
                e = take.edge(i0, j_rest_arrive, jb_move, True, i_prev, min_rest=SHORT_END_REST)
            T_arrive = float(T_p[j0]) if e is None else e
            if keys:
                e = movement_stop_at(take, ta, [ends[0]] + keys, True)
                e = arrival_at_keys_rate(take, keys, ta) if e is None else e
                if e is not None:
                    T_arrive = e
            if not T_arrive < T_leave:
                T_arrive, T_leave = float(T_p[j0]), float(T_p[j1])
            best = (best[0], j0, j1, T_arrive, T_leave)
        if i0 == 0:
            # a hold at the very start lasts until the performer first leaves the start
            if best is not None and best[1] <= j_first + 1:
                holds.append(Anchor(ta, tb, ends[0].T0, max(best[4], ends[0].T0 + gap), "hold", "dwell at start"))
            else:
                holds.append(Anchor(ta, tb, ends[0].T0, ends[0].T0 + gap, "hold", "no dwell at start"))
                notes.append(f"hold {ta:.3f}-{tb:.3f} s at the start: the performance does not wait there; "
                             f"it now lasts {gap:.3f} s")
            continue
        if i1 == len(t_m) - 1:
            if best is not None and best[2] >= j_last - 1:
                holds.append(Anchor(ta, tb, min(best[3], ends[1].T0 - gap), ends[1].T0, "hold", "dwell at end"))
                continue
            # a hand that creeps while it rests stays within no radius: when it came to rest, from its motion
            Tb = take.neighbour_T(ta, True)
            j_move = int(np.searchsorted(T_p, Tb)) if Tb is not None else (j_first + j_last) // 2
            e = movement_stop_at(take, ta, [ends[0]] + keys, True) if keys else None
            e = arrival_at_keys_rate(take, keys, ta) if e is None and keys else e
            if e is None:
                e = take.edge(i0, j_last, j_move, True, i_prev)
            if e is not None and (Tb is None or e > Tb + gap) and e < ends[1].T0 - gap:
                holds.append(Anchor(ta, tb, e, ends[1].T0, "hold", "rest at end"))
            else:
                holds.append(Anchor(ta, tb, ends[1].T0 - gap, ends[1].T0, "hold", "no dwell at end"))
                notes.append(f"hold {ta:.3f}-{tb:.3f} s at the end: the performance does not wait there; "
                             f"it now lasts {gap:.3f} s")
            continue
        if best is not None:
            holds.append(Anchor(ta, tb, best[3], best[4], "hold", "dwell"))
        else:
            holds.append(Anchor(ta, tb, Tex - gap / 2, Tex + gap / 2, "hold", "no dwell"))
            notes.append(
                f"hold {ta:.3f}-{tb:.3f} s: the performer did not pause there; it now lasts {gap:.3f} s "
                "(pause the pointer where the object should wait)"
            )
    return holds


def _ends_on_pen(take: PenOnPath, ends: list[Anchor], holds: list[Anchor], inner: list[Anchor], j_first: int,
                 j_last: int, gap: float, pinned: tuple[bool, bool] = (False, False)) -> None:
    """Move the ends (in place) to where the pen leaves the start and comes to rest at the end.

    A reaction lag and the rest after the stroke are not part of the
    timing; an end that a hold already holds, or that the user pinned
    (``pinned``: the start's, the end's), stays.  ``inner`` are the
    anchors between the ends (keys, correspondences and pins).
    """
    motion, timing, X = take.motion, take.timing, take.X
    t_m, T_p = motion.t, timing.t
    n_m = len(t_m)
    inner_T = sorted(a.T0 for a in inner)
    inner_t = sorted(a.t0 for a in inner)
    # the pen resting at an end of the path before (after) the matched part: an onset there is the end
    tol_end = take.end_tol
    n_t = len(T_p)
    # (the part of the take cut off before the match is a rest, not overshoot, when the pen hardly moves)
    rest0 = 0 if float(np.ptp(X[: j_first + 1], axis=0).max()) <= tol_end else j_first
    rest1 = n_t - 1 if float(np.ptp(X[j_last:], axis=0).max()) <= tol_end else j_last
    # the pen's way out of (into) an end is read up to the first (last) inner anchor at least ``far``
    # along the path from it: densely keyed (baked) animation has its next key a few pixels away, where
    # the pen has not yet clearly left the rest
    far = max(8.0 * max(2.0 * take.noise, 0.5), 0.02 * motion.size)
    s_in = motion.arc[np.minimum(np.searchsorted(t_m, np.asarray(inner_t, dtype=np.float64)), n_m - 1)]
    away_a = np.nonzero(s_in - motion.arc[0] >= far)[0]
    away_b = np.nonzero(motion.arc[-1] - s_in >= far)[0]
    k_a = int(away_a[0]) if away_a.size else 0
    k_b = int(away_b[-1]) if away_b.size else len(inner_t) - 1
    j_a = int(np.searchsorted(T_p, inner_T[k_a])) if inner_T else j_first + (j_last - j_first) // 4
    i_a = int(np.searchsorted(t_m, inner_t[k_a])) if inner_t else n_m // 4
    j_b = int(np.searchsorted(T_p, inner_T[k_b])) if inner_T else j_last - (j_last - j_first) // 4
    i_b = int(np.searchsorted(t_m, inner_t[k_b])) if inner_t else 3 * n_m // 4
    if not pinned[0] and not any(h.t0 == t_m[0] for h in holds):
        # (from a key at least 2 % of the size away, for a device that reports whole pixels: a baked first key a
        # pixel or two off leaves the start to the reading on the speed, which such a device shows as steps)
        e = movement_stop_at(take, float(t_m[0]), [a for a in inner if a.kind == "key"] + holds + [ends[1]], False,
                             0.02 * motion.size if take.quantum > 0 else 0.0)
        if e is None:
            e = take.edge(0, rest0, j_a, False, i_a, by_speed=True)
        if e is not None and e < (inner_T[0] if inner_T else ends[1].T0) - gap:
            ends[0] = Anchor(ends[0].t0, ends[0].t1, e, e, "start", "where the pen leaves the start")
    if not pinned[1] and not any(h.t1 == t_m[-1] for h in holds):
        keys = [a for a in inner if a.kind == "key"]
        e = movement_stop_at(take, float(t_m[-1]), [ends[0]] + holds + keys, True)
        if e is None:
            e = arrival_at_keys_rate(take, keys, float(t_m[-1]))
        if e is None:
            e = take.edge(n_m - 1, rest1, j_b, True, i_b, strict=True)
        if e is not None and e > (inner_T[-1] if inner_T else ends[0].T0) + gap:
            ends[1] = Anchor(ends[1].t0, ends[1].t1, e, e, "end", "where the pen comes to rest at the end")


def _in_order(ends: list[Anchor], holds: list[Anchor], pins: list[Anchor], keys: list[Anchor],
              feats: list[Anchor], gap: float, notes: list[str]) -> list[Anchor]:
    """Ends (or holds touching them), pins, holds, keys, correspondences inserted in that priority, in order."""
    anchors: list[Anchor] = []
    # ends first; a hold touching an end replaces that end
    start_hold = next((h for h in holds if h.t0 == ends[0].t0), None)
    end_hold = next((h for h in holds if h.t1 == ends[1].t1), None)
    at_ends = (start_hold, end_hold)
    start_hold, end_hold = _make_room(start_hold, end_hold, pins, gap, notes)
    anchors.append(start_hold or ends[0])
    anchors.append(end_hold or ends[1])
    if anchors[0].T1 + gap > anchors[1].T0:
        anchors[0], anchors[1] = _split_holds(anchors[0], anchors[1], gap, notes)
    # pins before holds: a hold whose pause lands on the wrong side of a pin gives way to the pin
    for a in pins:
        if not _insert(anchors, a, gap):
            raise RetimeError(
                f"pin {a.t0:.3f} s -> {a.T0:.3f} s crosses another pin or a hold at an end; pins must keep the order"
            )
    for h in holds:
        if any(h is e for e in at_ends):
            continue
        if not _insert(anchors, h, gap):
            notes.append(f"hold {h.t0:.3f}-{h.t1:.3f} s could not be placed in order; it follows the arc mapping")
    placed = [a for a in keys if _insert(anchors, a, gap)]
    # a correspondence at a key the pen's own reading timed gives way to it, and is no loss (the demo's bounces:
    # every bottom is a key and a feature, 1-4 ms apart); one that fits nowhere else is dropped
    at_key = {a.t0: a.T0 for a in placed}
    dropped, on_keys, apart = 0, 0, 0.0
    for a in feats:
        if _insert(anchors, a, gap):
            continue
        if a.t0 in at_key:
            on_keys, apart = on_keys + 1, max(apart, abs(a.T0 - at_key[a.t0]))
        else:
            dropped += 1
    if on_keys:
        notes.append(f"{on_keys} correspondence(s) fall on keys timed by the pen itself (where it passed, turned or "
                     f"rested there), {1000.0 * apart:.0f} ms from them at most")
    if dropped:
        notes.append(f"{dropped} correspondence(s) dropped: they fell inside a hold or out of order")
    return anchors


def _make_room(start_hold: Anchor | None, end_hold: Anchor | None, pins: list[Anchor], gap: float,
               notes: list[str]) -> tuple[Anchor | None, Anchor | None]:
    """The holds at the ends shortened (to at least ``gap`` seconds) to end before the first pin, begin after the last.

    A pin is the user's (or the correspondence's): a performer who dwelt at an end past the moment a pin puts
    on the path had not yet left it, so the hold gives way, with a note; a pin within ``gap`` of the take's
    ends still crosses it.
    """
    if not pins:
        return start_hold, end_hold
    first = min(a.T0 for a in pins)
    last = max(a.T1 for a in pins)
    if start_hold is not None and start_hold.T1 + gap > first:
        T1 = max(start_hold.T0 + gap, first - gap)
        notes.append(f"hold {start_hold.t0:.3f}-{start_hold.t1:.3f} s at the start shortened to end at {T1:.3f} s, "
                     f"before the pin at {first:.3f} s")
        start_hold = replace(start_hold, T1=T1)
    if end_hold is not None and end_hold.T0 < last + gap:
        T0 = min(end_hold.T1 - gap, last + gap)
        notes.append(f"hold {end_hold.t0:.3f}-{end_hold.t1:.3f} s at the end shortened to begin at {T0:.3f} s, "
                     f"after the pin at {last:.3f} s")
        end_hold = replace(end_hold, T0=T0)
    return start_hold, end_hold


def _split_holds(first: Anchor, last: Anchor, gap: float, notes: list[str]) -> tuple[Anchor, Anchor]:
    """The anchors at the take's ends (a hold or an end each) when the holds among them overlap in the take.

    Two dwells read at the ends that run into each other (a take that hardly leaves either end) meet half way
    through their overlap, a least key gap ``gap`` (seconds) apart, each lasting at least ``gap``; a hold
    against a plain end stops ``gap`` short of it; with a note.  Raises :class:`RetimeError` where the take
    between its ends is too short even for that.
    """
    hold0, hold1 = first.kind == "hold", last.kind == "hold"
    T1, T0 = first.T1, last.T0
    if hold0 and hold1:
        mid = 0.5 * (first.T1 + last.T0)
        T1 = max(first.T0 + gap, mid - 0.5 * gap)
        T0 = min(last.T1 - gap, T1 + gap)  # (T1 >= mid - gap / 2: they meet half way)
    elif hold0:
        T1 = last.T0 - gap
    elif hold1:
        T0 = first.T1 + gap
    if not (hold0 or hold1) or T1 < first.T0 + (gap if hold0 else 0.0) or T0 > last.T1 - (gap if hold1 else 0.0) \
            or T1 + gap > T0 + 1e-12:
        raise RetimeError("the performance is too short for the holds at its ends")
    notes.append(f"the holds at the start and the end ran into each other in the performance: the one at the start "
                 f"now ends at {T1:.3f} s, the one at the end begins at {T0:.3f} s")
    return replace(first, T1=T1), replace(last, T0=T0)
