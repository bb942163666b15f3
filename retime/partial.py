"""Partial retakes: perform one span of the animation again and splice its timing in.

The original scene never changes.  The current retiming is a
:class:`~retime.warp.TimeWarp` ``W_cur`` from original animation time to
current time, with knots at the free key times (:func:`retime.retime.warp_knots`;
the identity for an unretimed scene).  A retake of the span ``[a, b]``
(original times, seconds, usually key times) is a performance of the
sub-path ``[a - overlap, b + overlap]`` (clipped to the animation).  It is
matched to that sub-path as a whole retiming would be, which gives a *take
warp* over the sub-range, and spliced with ``W_cur`` by slopes
(:func:`splice_warps`):

* in ``[a, b]`` the new warp has the take's slope: the span lasts as long
  as it was performed;
* before ``a - overlap`` it has the current slope and every knot keeps its
  current time; after ``b + overlap`` too, so every later knot moves by one
  constant (the span got longer or shorter);
* in each overlap the slope blends from the current one to the take's with
  a smoothstep weight (0 at the far end, 1 at the span).  ``overlap = 0``
  gives hard seams.

The spliced warp is applied to the *original* channels
(:func:`retime.retime.apply_warp`), so the path stays exactly the same and
retakes can follow each other, each one's result warp being the next one's
base.  See docs/partial-retakes.md.
"""

from __future__ import annotations

from dataclasses import replace
from typing import Callable

import numpy as np

from retime.camera import View
from retime.correspondence import Correspondence, sub_motion
from retime.errors import RetimeError
from retime.paths import MotionPath, TimingPath, motion_path
from retime.performance import Performance
from retime.anchors import Anchor, desired_times
from retime.retime import (
    RetimeOptions,
    RetimeResult,
    SpanInfo,
    apply_warp,
    check_moves,
    check_target,
    effective_gap,
    match_take,
    snap_knots,
    strictly_increasing,
    warp_knots,
)
from retime.scene import Animation, Scene, Target
from retime.warp import TimeWarp

__all__ = ["SpanInfo", "span_motion", "splice_warps", "retime_span", "identity_warp"]

_TOL = 1e-9  # relative to the animation's key range


def identity_warp(scene: Scene, animation: Animation, target: Target) -> TimeWarp:
    """The warp of an unretimed scene: identity on the free key times of ``target``'s channels.

    Returns
    -------
    TimeWarp
        Knots at :func:`retime.retime.warp_knots`, new times equal to old, seconds.
    """
    key_times, knot_ok = warp_knots(scene, animation, target)
    knots = key_times[knot_ok]
    if knots.shape[0] < 2:
        raise RetimeError("only one key time can move freely; nothing to retime")
    return TimeWarp(knots, knots.copy())


def _check_span(span: tuple[float, float], overlap: float, t_lo: float, t_hi: float) -> tuple[float, float, float, float]:
    """Validate a span and an overlap against the key range; (a, b, overlap before, overlap after)."""
    try:
        a, b = (float(v) for v in span)
    except (TypeError, ValueError):
        raise RetimeError(f"span {span!r}: expected (a, b), two times in seconds with a < b") from None
    if not (np.isfinite(a) and np.isfinite(b)):
        raise RetimeError(f"span ({a}, {b}): expected two finite times in seconds")
    if not b > a:
        raise RetimeError(f"span ({a:.6g}, {b:.6g}) s: expected a < b (the first key of the span, then the last)")
    tol = _TOL * max(t_hi - t_lo, 1e-300)
    if a < t_lo - tol or b > t_hi + tol:
        raise RetimeError(
            f"span ({a:.6g}, {b:.6g}) s: expected a span inside the animation's keys, "
            f"[{t_lo:.6g}, {t_hi:.6g}] s"
        )
    a, b = max(a, t_lo), min(b, t_hi)
    try:
        ov = float(overlap)
    except (TypeError, ValueError):
        raise RetimeError(f"overlap {overlap!r}: expected seconds >= 0") from None
    if not (np.isfinite(ov) and ov >= 0):
        raise RetimeError(f"overlap {overlap!r}: expected a finite number of seconds >= 0 (0 for hard seams)")
    return a, b, min(ov, a - t_lo), min(ov, t_hi - b)


def span_motion(motion: MotionPath, a: float, b: float) -> tuple[MotionPath, int]:
    """The part of a motion path between the samples nearest ``a`` and ``b``.

    Every key time is a sample of a motion path, so a span between key
    times starts and ends exactly on them, and the sub-path holds every
    sample (key times included) between them.

    Parameters
    ----------
    motion : MotionPath
        The full path, ``n`` samples.
    a, b : float
        Original animation times, seconds, ``a < b``, within the path.

    Returns
    -------
    sub : MotionPath
        Samples ``i0 .. i1`` (inclusive), arc length from 0 at ``i0``.
    i0 : int
        Index of ``sub``'s first sample in ``motion``: sub-path sample ``j``
        is full-path sample ``j + i0``.

    Raises
    ------
    RetimeError
        ``a >= b``, a time outside the path, or fewer than two samples between them.
    """
    t = motion.t
    a, b = float(a), float(b)
    if not (np.isfinite(a) and np.isfinite(b) and b > a):
        raise RetimeError(f"span_motion: expected finite times a < b, seconds, got a={a!r}, b={b!r}")
    tol = _TOL * max(float(t[-1] - t[0]), 1e-300)
    if a < t[0] - tol or b > t[-1] + tol:
        raise RetimeError(
            f"span_motion: [{a:.6g}, {b:.6g}] s is not inside the motion path's [{t[0]:.6g}, {t[-1]:.6g}] s"
        )

    def nearest(x: float, prefer_low: bool) -> int:
        k = int(np.searchsorted(t, x))
        if k <= 0:
            return 0
        if k >= t.shape[0]:
            return t.shape[0] - 1
        lo, hi = x - t[k - 1], t[k] - x
        if lo < hi or (lo == hi and prefer_low):
            return k - 1
        return k

    i0, i1 = nearest(a, True), nearest(b, False)
    if i1 <= i0:
        raise RetimeError(
            f"span_motion: [{a:.6g}, {b:.6g}] s holds fewer than two samples of the motion path; choose a longer span"
        )
    return sub_motion(motion, i0, i1), i0


def _slope_at(w: TimeWarp, x: np.ndarray) -> np.ndarray:
    """``d new / d old`` of a warp at old times ``x`` (not at its knots), shape like ``x``."""
    x = np.asarray(x, dtype=np.float64)
    if w.old.shape[0] < 2:
        return np.ones(x.shape)
    s = w.slopes()
    i = np.searchsorted(w.old, x, side="right") - 1
    inside = (i >= 0) & (i < s.shape[0])
    return np.where(inside, s[np.clip(i, 0, s.shape[0] - 1)], 1.0)


def _weight_integral(s: np.ndarray, L: float, a: float, b: float, R: float) -> np.ndarray:
    """``∫_L^s w``, where the weight ``w`` rises from 0 at L to 1 at a (smoothstep), is 1 on [a, b], falls to 0 at R."""
    s = np.clip(np.asarray(s, dtype=np.float64), L, R)
    ov_l, ov_r = a - L, R - b

    def F(x: np.ndarray) -> np.ndarray:  # ∫_0^x (3u² - 2u³) du
        return x**3 - 0.5 * x**4

    out = np.empty(s.shape)
    left = s < a
    mid = (s >= a) & (s <= b)
    right = s > b
    out[left] = ov_l * F((s[left] - L) / ov_l) if ov_l > 0 else 0.0
    out[mid] = 0.5 * ov_l + (s[mid] - a)
    out[right] = 0.5 * ov_l + (b - a) + ov_r * (0.5 - F((R - s[right]) / ov_r)) if ov_r > 0 else 0.0
    return out


def splice_warps(
    base: TimeWarp,
    take: TimeWarp,
    span: tuple[float, float],
    overlap: float,
    knots: np.ndarray,
) -> TimeWarp:
    """Splice a take's timing of ``[a, b]`` into a base warp, blending the slopes over the overlaps.

    The new warp ``W`` starts where the base does and has the slope
    ``W' = (1 - w) base' + w take'`` where the weight ``w`` is 0 before
    ``a - overlap``, rises by smoothstep to 1 at ``a``, is 1 on ``[a, b]``,
    falls by smoothstep to 0 at ``b + overlap`` and is 0 after it.  The
    integral is exact (piecewise: both warps are piecewise linear), so

    * knots at or before ``a - overlap`` keep exactly their base times;
    * knot intervals inside ``[a, b]`` are the take's;
    * knots at or after ``b + overlap`` are the base times plus one constant;
    * knot intervals in an overlap have a slope between the base's and the take's.

    The take's own origin does not matter: only its slopes are used.

    Parameters
    ----------
    base : TimeWarp
        The current warp, original time to current time, seconds.
    take : TimeWarp
        The performed timing, original time to performance time, seconds;
        must cover ``[a - overlap, b + overlap]`` (clipped to the knots' range).
    span : (float, float)
        ``(a, b)``, original times, seconds, inside the knots' range, ``a < b``.
    overlap : float
        Blend length on each side, seconds of original time, >= 0; clipped
        on each side to the knots' range.
    knots : ndarray, shape (k,)
        Original times to put in the new warp (the free key times), seconds,
        strictly increasing, k >= 2; their range is the animation's.

    Returns
    -------
    TimeWarp
        ``TimeWarp(knots, new times)``, strictly increasing.

    Raises
    ------
    RetimeError
        Bad knots, span or overlap; a take that does not cover the span and its overlaps.
    """
    knots = np.asarray(knots, dtype=np.float64).reshape(-1)
    if knots.shape[0] < 2 or not np.all(np.isfinite(knots)) or not np.all(np.diff(knots) > 0):
        raise RetimeError(f"splice_warps: knots must be k >= 2 finite, strictly increasing times, got {knots.shape[0]}")
    t_lo, t_hi = float(knots[0]), float(knots[-1])
    a, b, ov_l, ov_r = _check_span(span, overlap, t_lo, t_hi)
    L, R = a - ov_l, b + ov_r
    tol = _TOL * (t_hi - t_lo)
    if take.old[0] > L + tol or take.old[-1] < R - tol:
        raise RetimeError(
            f"splice_warps: the take covers [{take.old[0]:.6g}, {take.old[-1]:.6g}] s of original time; it must cover "
            f"the span and its overlaps, [{L:.6g}, {R:.6g}] s"
        )
    # breakpoints: everywhere either slope or the weight's formula changes, and the knots
    P = np.unique(np.concatenate([[L, a, b, R], base.old, take.old, knots]))
    P = P[(P >= L) & (P <= R)]
    D = np.zeros(P.shape)  # ∫_L^P w (take' - base')
    if P.shape[0] > 1:
        mids = 0.5 * (P[:-1] + P[1:])
        delta = _slope_at(take, mids) - _slope_at(base, mids)
        D[1:] = np.cumsum(delta * np.diff(_weight_integral(P, L, a, b, R)))

    def d_at(x: np.ndarray) -> np.ndarray:
        return D[np.searchsorted(P, x)]  # x are breakpoints

    base_k = base(knots)
    new_a = float(base(a)[0] + d_at(np.array([a]))[0])
    c_a = new_a - float(take(a)[0])
    new_b = float(take(b)[0]) + c_a
    d_b = float(d_at(np.array([b]))[0])
    base_b = float(base(b)[0])
    new_R = new_b + (float(base(R)[0]) - base_b) + (float(d_at(np.array([R]))[0]) - d_b)
    shift_R = new_R - float(base(R)[0])

    new = base_k.copy()
    left = (knots > L) & (knots < a)
    mid = (knots >= a) & (knots <= b)
    right = (knots > b) & (knots < R)
    after = knots >= R
    if R == b:
        after = knots > b
    new[left] = base_k[left] + d_at(knots[left])
    new[mid] = take(knots[mid]) + c_a
    new[right] = new_b + (base_k[right] - base_b) + (d_at(knots[right]) - d_b)
    new[after] = base_k[after] + shift_R
    if not np.all(np.diff(new) > 0):
        # only rounding can bring two knots together (both slopes are positive)
        new = strictly_increasing(new, 1e-12 * max(abs(new).max(), t_hi - t_lo, 1e-300))
    return TimeWarp(knots, new)


def _take_warp(inside: np.ndarray, L: float, R: float, tol: float, anchors: list[Anchor], motion: MotionPath,
               timing: TimingPath, gap: float) -> TimeWarp:
    """The take's own warp over the performed sub-range ``[L, R]``: performed times at its knots and at its ends.

    ``inside`` are the free knots within ``[L, R]`` (seconds); an end of the
    sub-range that is not a knot is added, a hair beyond its neighbour if
    need be, so the warp stays strictly increasing.
    """
    lo_extra = inside.size == 0 or inside[0] > L + tol
    hi_extra = inside.size == 0 or inside[-1] < R - tol
    q = np.concatenate([[L] if lo_extra else [], inside, [R] if hi_extra else []])
    vals = desired_times(q, anchors, motion, timing)
    is_knot = np.ones(q.shape, dtype=bool)
    is_knot[0] = not lo_extra
    is_knot[-1] = not hi_extra
    if np.any(is_knot):
        vals[is_knot] = strictly_increasing(vals[is_knot], gap)
    eps = 1e-9 * max(float(np.ptp(vals)), gap)
    if lo_extra and q.shape[0] > 1 and vals[0] >= vals[1]:
        vals[0] = vals[1] - eps
    if hi_extra and q.shape[0] > 1 and vals[-1] <= vals[-2]:
        vals[-1] = vals[-2] + eps
    return TimeWarp(q, vals)


def retime_span(
    scene: Scene,
    animation: Animation,
    target: Target,
    performance: Performance,
    base_warp: TimeWarp | None = None,
    opts: RetimeOptions | None = None,
    *,
    view_factory: Callable[[np.ndarray], View] | None = None,
    motion: MotionPath | None = None,
    correspondence: Correspondence | None = None,
    measure: bool = True,
) -> RetimeResult:
    """Retime one span of the animation to a take of it, keeping the rest of the current timing.

    Parameters
    ----------
    scene, animation, target
        The *original* scene, animation and target (never modified).
    performance : Performance
        The take of the span (:class:`retime.performance.Performance`, as for
        :func:`retime.retime.retime_animation`).  ``performance.span``
        (``against.span``) is ``(a, b)``: the performed span, original
        animation times, seconds, usually key times, inside the animation's
        keys; ``performance.overlap`` the seconds of original time on each
        side over which the new timing blends into the current one (clipped
        to the animation; the take performs ``[a - overlap, b + overlap]``).
        :meth:`Performance.retake` makes one.
    base_warp : TimeWarp or None
        The current retiming, original time to current time (the ``warp``
        of the last result); None for an unretimed scene
        (:func:`identity_warp`).
    opts : RetimeOptions
        As for a whole retiming.  ``start``: when given, every new time is
        shifted so the first key lands on it; when None the first key keeps
        its current time (``base_warp`` at the first key), as every key
        before ``a - overlap`` does.  ``pins`` are (original time, take time)
        pairs within the performed sub-range.
    view_factory : callable, optional
        ``world path (m, 3) -> View`` the take was drawn in, called with the
        full path (the sub-path is shown in the same view); default
        :meth:`Performance.view_factory`.
    motion : MotionPath, optional
        The full motion path of the original animation in the view, sampled
        before (the studio keeps one).
    correspondence : Correspondence, optional
        A correspondence of the performed sub-path (:func:`span_motion` of
        ``[a - overlap, b + overlap]``) and the take's timing path, e.g.
        edited by hand; computed with ``opts.method`` when None.
    measure : bool
        Measure the spatial deviation over the whole path.

    Returns
    -------
    RetimeResult
        ``motion`` is the full path, ``warp`` the spliced warp (original to
        new time, the next retake's base), ``correspondence`` and
        ``anchors`` belong to the sub-path, ``span`` says where it is
        (:class:`SpanInfo`: sub-path sample ``j`` is ``motion`` sample
        ``j + span.i0``), ``offset`` is new time minus take time inside the
        span.

    Raises
    ------
    RetimeError
        A bad span or overlap, a target or span that does not move, or
        anything a whole retiming raises.
    """
    opts = opts or RetimeOptions()
    notes: list[str] = []
    if performance.span is None:
        raise RetimeError(f"{performance.name}: a partial retake needs the span it performs "
                          "(Performance.retake(span, overlap))")
    span, overlap = performance.span, performance.overlap
    _chans, _driving, tname = check_target(scene, animation, target)
    gap = effective_gap(opts)
    o = replace(opts, min_key_gap=gap)
    key_times, knot_ok = warp_knots(scene, animation, target)
    knots = key_times[knot_ok]
    if knots.shape[0] < 2:
        raise RetimeError("only one key time can move freely; nothing to retime")
    t_lo, t_hi = float(key_times[0]), float(key_times[-1])
    a, b, ov_l, ov_r = _check_span(span, overlap, t_lo, t_hi)
    L, R = a - ov_l, b + ov_r

    if motion is None:
        vf = view_factory or performance.view_factory(scene, animation)
        motion = motion_path(scene, animation, target, vf, opts.samples)
    check_moves(motion, tname)
    if base_warp is None:
        base_warp = TimeWarp(knots, knots.copy())
    sub, i0 = span_motion(motion, L, R)
    if not sub.arc[-1] > 1e-9 * max(motion.size, 1.0):
        raise RetimeError(
            f"target {tname!r} does not move in view {motion.view.name!r} between {L:.6g} and {R:.6g} s; "
            "choose a span where it moves"
        )
    tol = _TOL * (t_hi - t_lo)
    inside = knots[(knots >= L - tol) & (knots <= R + tol)]
    timing, anchor_motion, corr, anchors = match_take(sub, performance, opts, o, correspondence, notes, inside)

    take = _take_warp(inside, L, R, tol, anchors, anchor_motion, timing, gap)

    base = base_warp
    if opts.start is not None:
        base = TimeWarp(base.old, base.new + (float(opts.start) - float(base(t_lo)[0])))
    spliced = splice_warps(base, take, (a, b), overlap, knots)
    warp = TimeWarp(knots, snap_knots(spliced.new, opts))
    offset = float(spliced(a)[0] - take(a)[0])

    applied = apply_warp(scene, animation, target, warp, opts, motion=motion, measure=measure)
    notes.append(
        f"partial retake of {a:.4g}-{b:.4g} s (performed {L:.4g}-{R:.4g} s, overlap {ov_l:.4g} s before, "
        f"{ov_r:.4g} s after); the rest keeps its timing"
    )
    notes.extend(applied.notes)
    info = SpanInfo(a, b, ov_l, ov_r, i0, i0 + int(sub.t.shape[0]) - 1)
    return RetimeResult(
        applied.scene, applied.animation, applied.channels, warp, motion, timing, corr, anchors, applied.keys,
        applied.deviation, notes, offset, info
    )
