"""Ease from the performer's speed: handle time offsets set so the speed at each key follows the take's.

After retiming, every key is where the performance puts it, but the speed
with which the animation enters and leaves a key is whatever the old
tangents give.  A take that slows to a stop into a key asks for an
ease-in there; one that leaves fast asks for no ease-out.

**Only time offsets change.**  A Bézier segment with 2-D handles is
``(t(s), v(s))`` for ``s`` in [0, 1]; its value path ``v(s)`` depends on
the value offsets alone, so changing the time offsets ``out_dt`` /
``in_dt`` re-parametrises the segment in time and leaves the path exactly
as it was.

**How.**  The take's mean speed over ``window`` seconds beside each key
(scaled to the path: path arc / take arc between the segment's two keys)
says how far along the segment the animation should be ``window`` seconds
after leaving its first key and before reaching its second.  The screen
arc length against the Bézier parameter is fixed by the value handles, so
those distances give two parameters ``s_out``, ``s_in``; the normalised
time curve ``X(s) = 3a s(1-s)^2 + 3(1-c) s^2(1-s) + s^3`` is linear in the
handle fractions ``a = out_dt / h`` and ``c = -in_dt / h``, so
``X(s_out) = window / h`` and ``X(s_in) = 1 - window / h`` are two linear
equations.  Their solution is kept in the triangle ``a, c >= MIN_HANDLE``,
``a + c <= MAX_SPAN`` (the handles inside their segment; least squares on
its edges otherwise).

**What limits it.**  Near the key the speed is
``|d screen / ds| / (dt / ds)``, with ``dt/ds(0) = 3 out_dt <= 3h``: a key
slows down only until its handle spans its segment, and how slow that is
depends on the value handle (the path's tangent).  With a value handle a
third of the segment long the speed at the key falls to about a third of
the mean at most; to stop dead, the value handle must be short or flat.
Key sides whose measured speed misses the wanted one by more than 5 % are
reported as ``limited``.

**What cannot ease.**

* ``LINEAR`` and ``STEP`` segments: no handles (``linear``).
* glTF ``CUBICSPLINE`` curves are Hermite in uniform time: the time
  offsets must stay a third of the segment for the file to hold them, so
  their existing keys cannot ease.  Their spans are eased instead by exact
  subdivision (``split``, :mod:`retime.subdivide`): a key inserted where the
  take's speed asks for it, in every channel keyed with the span, the
  path the same to rounding.
* A segment in which several driving channels move but do not share its
  key times and normalised handles (``out of step``): changing one
  channel's timing inside the segment would move the path.

Channels of the target that do not move it (its own rotation, say) are
eased with the segment when they share its keys and handles, so they stay
in step with the motion; otherwise they are left as they are.
"""

from __future__ import annotations

import copy
from dataclasses import dataclass, field, replace

import numpy as np

from retime.camera import View
from retime.curves import Curve, Interp, solve_bezier_time
from retime.errors import RetimeError
from retime.paths import TimingPath
from retime.scene import Animation, Channel, Scene, Target

#: shortest eased handle time offset, as a fraction of its segment
MIN_HANDLE = 0.02
#: the two handles of a segment share at most this fraction of it
MAX_SPAN = 0.999
#: default one-sided window over which the take's speed at a key is measured, seconds
WINDOW = 0.04

_TOL = 1e-9


@dataclass
class Segment:
    """One span between consecutive key times of the driving channels.

    Attributes
    ----------
    t0, t1 : float
        Its new (retimed) key times, seconds.
    status : str
        ``ok`` (eased by its handles), ``split`` (glTF ``CUBICSPLINE``:
        eased by exact subdivision, see :mod:`retime.subdivide`), ``still``
        (no driving channel moves in it), ``linear``, ``out of step``.
    a, c : float
        Normalised time offsets ``out_dt / h`` and ``-in_dt / h`` before.
    a_new, c_new : float
        After (equal to ``a``, ``c`` unless eased).
    members : list of (int, int)
        (channel index in the animation, segment index in its curve) of
        every curve whose handles were set (or, for ``split``, that was split).
    cuts : list of (float, float, float)
        For ``split``: (curve parameter, old time, new time) of each key
        inserted, seconds; empty where the speed already met the take's.
    """

    t0: float
    t1: float
    status: str
    a: float = 1 / 3
    c: float = 1 / 3
    a_new: float = 1 / 3
    c_new: float = 1 / 3
    members: list[tuple[int, int]] = field(default_factory=list)
    cuts: list[tuple[float, float, float]] = field(default_factory=list)


@dataclass
class KeyEase:
    """The speed at one key time, screen pixels per second, on each side.

    ``before`` and ``after`` are the animation's mean speeds over the
    window beside the key before and after easing, ``wanted`` the take's
    (scaled to the path); NaN on a side that was not eased.  ``status`` per side: ``eased``, ``limited``
    (the handle could not reach the wanted speed), ``no take`` (the take
    does not move over the segment), or the segment's status (``linear``, ``out of step``, ...).
    """

    time: float
    before_in: float = np.nan
    wanted_in: float = np.nan
    after_in: float = np.nan
    status_in: str = "-"
    before_out: float = np.nan
    wanted_out: float = np.nan
    after_out: float = np.nan
    status_out: str = "-"


@dataclass
class EaseResult:
    """An eased animation.

    Attributes
    ----------
    scene : Scene
        A copy with the eased animation in place of the given one.
    animation : Animation
    channels : list of Channel
        The target's channels (:meth:`Scene.target_channels` order), eased.
    segments : list of Segment
    keys : list of KeyEase
    notes : list of str
    deviation : dict
        ``max_world`` (scene units) and ``max_pixels``: the largest distance
        between the animation before easing at ``t`` and after easing at
        the time the same curve parameter is reached (exact
        re-parametrisation, so rounding only).
    """

    scene: Scene
    animation: Animation
    channels: list[Channel]
    segments: list[Segment]
    keys: list[KeyEase]
    notes: list[str]
    deviation: dict

    def time_map(self, t: np.ndarray) -> np.ndarray:
        """Map times of the animation before easing to when it reaches the same point after.

        Parameters
        ----------
        t : array_like, shape (m,)
            Seconds of the un-eased (retimed) animation.

        Returns
        -------
        ndarray, shape (m,)
            Seconds of the eased animation; unchanged outside eased segments.
        """
        return ease_time_map(self.segments, t)


def ease_time_map(segments: list[Segment], t: np.ndarray) -> np.ndarray:
    """The re-parametrisation of time done by easing (see :meth:`EaseResult.time_map`).

    In an eased segment a time ``t`` is reached at Bézier parameter ``s``
    with ``X_{a, 1-c}(s) = (t - t0) / h``; after easing the same ``s`` is
    reached at ``t0 + h X_{a', 1-c'}(s)``.  In a split segment (Hermite:
    time is the parameter) the map is piecewise linear through its cuts.

    Parameters
    ----------
    segments : list of Segment
    t : array_like, shape (m,)
        Seconds of the un-eased animation.

    Returns
    -------
    ndarray, shape (m,)
        Seconds of the eased animation.
    """
    tt = np.atleast_1d(np.asarray(t, dtype=np.float64))
    out = tt.copy()
    for sg in segments:  # split segments: piecewise linear through the moved cuts
        if sg.status == "split" and sg.cuts:
            m = (tt > sg.t0) & (tt < sg.t1)
            out[m] = np.interp(tt[m], [sg.t0] + [c[1] for c in sg.cuts] + [sg.t1],
                               [sg.t0] + [c[2] for c in sg.cuts] + [sg.t1])
    ok = [sg for sg in segments if sg.status == "ok"]
    if not ok:
        return out
    t0 = np.array([sg.t0 for sg in ok])
    t1 = np.array([sg.t1 for sg in ok])
    j = np.searchsorted(t0, tt, side="right") - 1
    jj = np.clip(j, 0, len(ok) - 1)
    m = (j >= 0) & (tt > t0[jj]) & (tt < t1[jj])
    if not np.any(m):
        return out
    k = jj[m]
    h = t1[k] - t0[k]
    a0 = np.array([sg.a for sg in ok])[k]
    c0 = np.array([sg.c for sg in ok])[k]
    a1 = np.array([sg.a_new for sg in ok])[k]
    c1 = np.array([sg.c_new for sg in ok])[k]
    sp = solve_bezier_time(a0, 1 - c0, (tt[m] - t0[k]) / h)
    out[m] = t0[k] + h * _bezier_time(a1, c1, sp)
    return out


def _bezier_time(a: np.ndarray, c: np.ndarray, s: np.ndarray) -> np.ndarray:
    """Normalised time ``X(s) = 3a s(1-s)^2 + 3(1-c) s^2(1-s) + s^3`` of a segment with handle fractions a, c."""
    w = 1 - s
    return 3 * a * s * w * w + 3 * (1 - c) * s * s * w + s * s * s


def take_speed(timing: TimingPath, T: np.ndarray, side: str, window: float) -> np.ndarray:
    """One-sided speed of the take, pixels per second of its own time.

    Parameters
    ----------
    timing : TimingPath
    T : ndarray, shape (m,)
        Performance times, seconds from its first sample.
    side : {"in", "out"}
        Over ``[T - window, T]`` (arriving) or ``[T, T + window]`` (leaving),
        clipped to the take.
    window : float or ndarray, shape (m,)
        Seconds.

    Returns
    -------
    ndarray, shape (m,)
        Mean speed over the window (arc of the lightly smoothed take / time);
        NaN where the window is empty.
    """
    T = np.asarray(T, dtype=np.float64)
    window = np.asarray(window, dtype=np.float64)
    t0, t1 = float(timing.t[0]), float(timing.t[-1])
    if side == "in":
        a, b = np.clip(T - window, t0, t1), np.clip(T, t0, t1)
    else:
        a, b = np.clip(T, t0, t1), np.clip(T + window, t0, t1)
    arc = np.interp(b, timing.t, timing.arc) - np.interp(a, timing.t, timing.arc)
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.where(b - a > 0, arc / (b - a), np.nan)


def _segment_of(c: Curve, mid: float) -> int:
    """Index of the curve segment containing time ``mid``, or -1 outside the keys."""
    if c.n_keys < 2 or not (c.times[0] < mid < c.times[-1]):
        return -1
    return int(np.searchsorted(c.times, mid, side="right") - 1)


def _span_facts(c: Curve, mids: np.ndarray, t0: np.ndarray, t1: np.ndarray, tol: float,
                keep_hermite: bool) -> dict:
    """What a curve allows in each span ``[t0[j], t1[j]]`` between the driving channels' key times.

    Parameters
    ----------
    c : Curve
    mids, t0, t1 : ndarray, shape (J,)
        Middles and ends of the spans, seconds.
    tol : float
        Seconds within which a key time counts as a span's end.
    keep_hermite : bool
        Curves read from glTF ``CUBICSPLINE`` samplers stay as they are.

    Returns
    -------
    dict
        ``k``: the curve's segment containing each middle (:func:`_segment_of`, -1
        outside its keys); ``bez``: that segment is Bézier; ``herm``: the curve must stay
        Hermite; ``aligned``: the segment's keys are the span's ends; ``a``, ``c``: its
        normalised handle time offsets (:func:`_normalised`).  Lists of length J.
    """
    J = mids.shape[0]
    if c.n_keys < 2:
        k = np.full(J, -1)
    else:
        inside = (c.times[0] < mids) & (mids < c.times[-1])
        k = np.where(inside, np.searchsorted(c.times, mids, side="right") - 1, -1)
    kk = np.clip(k, 0, max(c.n_keys - 2, 0))
    if c.n_keys < 2:
        bez = np.zeros(J, dtype=bool)
        aligned = bez
        a = cc = np.full(J, np.nan)
    else:
        bez = c.interp[kk] == Interp.BEZIER
        aligned = (np.abs(c.times[kk] - t0) <= tol) & (np.abs(c.times[kk + 1] - t1) <= tol)
        h = c.times[kk + 1] - c.times[kk]
        a = c.out_dt[kk] / h
        cc = -c.in_dt[kk + 1] / h
    return {"k": k.tolist(), "bez": bez.tolist(), "aligned": aligned.tolist(), "a": a.tolist(), "c": cc.tolist(),
            "herm": bool(keep_hermite and "hermite" in c.meta)}


def _normalised(c: Curve, k: int) -> tuple[float, float]:
    h = c.times[k + 1] - c.times[k]
    return float(c.out_dt[k] / h), float(-c.in_dt[k + 1] / h)


#: Bézier parameters at which each eased segment's arc length is tabulated
_TABLE = np.linspace(0.0, 1.0, 97)


def _rows_interp(x: np.ndarray, xp: np.ndarray, fp: np.ndarray) -> np.ndarray:
    """``np.interp(x[i], xp[i], fp[i])`` for every row ``i`` at once.

    Parameters
    ----------
    x : ndarray, shape (k,) or (k, q)
        One query per row, or ``q`` of them (answered in one search).
    xp, fp : ndarray, shape (k, m)
        Rows of ``xp`` increasing.

    Returns
    -------
    ndarray, shape of ``x``
    """
    k, m = xp.shape
    x = np.asarray(x, dtype=np.float64)
    r = np.arange(k)
    if x.ndim == 2:
        r = r[:, None]
    # one searchsorted for all rows: row i mapped into [2i, 2i + 1]
    lo, hi = xp[:, 0], xp[:, -1]
    width = np.where(hi > lo, hi - lo, 1.0)
    flat = ((xp - lo[:, None]) / width[:, None] + 2 * np.arange(k)[:, None]).reshape(-1)
    if x.ndim == 2:
        lo, width = lo[:, None], width[:, None]
    zq = np.clip((x - lo) / width, 0.0, 1.0) + 2 * r
    j = np.searchsorted(flat, zq) - r * m
    j = np.clip(j, 1, m - 1)
    x0, x1 = xp[r, j - 1], xp[r, j]
    y0, y1 = fp[r, j - 1], fp[r, j]
    with np.errstate(divide="ignore", invalid="ignore"):
        u = np.where(x1 > x0, (x - x0) / (x1 - x0), 0.0)
    return y0 + np.clip(u, 0.0, 1.0) * (y1 - y0)


def _solve_handles(s_out: np.ndarray, s_in: np.ndarray, f: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Handle fractions that reach parameter ``s_out`` at normalised time ``f`` and ``s_in`` at ``1 - f``.

    ``X(s) - s^3 = a 3s(1-s)^2 + b 3s^2(1-s)`` with ``b = 1 - c`` is linear
    in ``(a, b)``: two equations, one per window.  Where their solution is
    outside the triangle ``a, c >= MIN_HANDLE``, ``a + c <= MAX_SPAN`` the
    point of the triangle with the least squared residual is taken (it lies
    on an edge).

    Parameters
    ----------
    s_out, s_in, f : ndarray, shape (k,)

    Returns
    -------
    a, c : ndarray, shape (k,)
    limited : ndarray of bool, shape (k,)
        The equations could not both be met.
    """
    def rows(s):
        w = 1 - s
        return 3 * s * w * w, 3 * s * s * w

    p0, q0 = rows(s_out)
    p1, q1 = rows(s_in)
    r0 = f - s_out ** 3
    r1 = (1 - f) - s_in ** 3
    det = p0 * q1 - q0 * p1
    with np.errstate(divide="ignore", invalid="ignore"):
        a = (r0 * q1 - q0 * r1) / det
        b = (p0 * r1 - r0 * p1) / det
    c = 1 - b
    m, S = MIN_HANDLE, MAX_SPAN
    bad = ~(np.isfinite(a) & np.isfinite(c) & (a >= m) & (c >= m) & (a + c <= S))
    if np.any(bad):
        P = [np.array([m, m]), np.array([S - m, m]), np.array([m, S - m])]
        best_f = np.full(bad.sum(), np.inf)
        best_a = np.full(bad.sum(), m)
        best_c = np.full(bad.sum(), m)
        e = (p0[bad], q0[bad], r0[bad]), (p1[bad], q1[bad], r1[bad])
        for A, B in ((P[0], P[1]), (P[0], P[2]), (P[1], P[2])):
            # residuals along the edge A + lam (B - A): rho_i(lam) = u_i + lam v_i
            u = [pp * A[0] + qq * (1 - A[1]) - rr for pp, qq, rr in e]
            v = [pp * (B[0] - A[0]) - qq * (B[1] - A[1]) for pp, qq, rr in e]
            den = v[0] * v[0] + v[1] * v[1]
            lam = np.clip(-(u[0] * v[0] + u[1] * v[1]) / np.maximum(den, 1e-300), 0.0, 1.0)
            fval = (u[0] + lam * v[0]) ** 2 + (u[1] + lam * v[1]) ** 2
            better = fval < best_f
            best_f = np.where(better, fval, best_f)
            best_a = np.where(better, A[0] + lam * (B[0] - A[0]), best_a)
            best_c = np.where(better, A[1] + lam * (B[1] - A[1]), best_c)
        a[bad], c[bad] = best_a, best_c
    return a, c, bad


_CURVE_ARRAYS = ("times", "values", "interp", "in_dt", "in_dv", "out_dt", "out_dv", "mode", "joined")


def _deep_copy(cv: Curve) -> Curve:
    """:meth:`Curve.copy` without checking the copy of a valid curve again (it is checked once eased)."""
    new = copy.copy(cv)
    for name in _CURVE_ARRAYS:
        setattr(new, name, getattr(cv, name).copy())
    new.meta = dict(cv.meta)
    return new


def _time_handles_copy(cv: Curve) -> Curve:
    """A copy of ``cv`` sharing everything but its time offsets, for evaluation only (not validated again)."""
    new = copy.copy(cv)
    new.out_dt = cv.out_dt.copy()
    new.in_dt = cv.in_dt.copy()
    return new


def _with_handles(animation: Animation, ok: list[Segment], a: np.ndarray, c: np.ndarray,
                  table_only: bool = False) -> Animation:
    """A copy of ``animation`` whose eased segments' member curves have handle fractions ``a``, ``c``.

    Handles broken where the in and out slopes at a key are no longer the same.  With
    ``table_only`` the copy is for evaluating the path only: its curves share all
    but their time offsets with the originals, and joins and checks are skipped.
    """
    new_curves: dict[int, Curve] = {}
    for i, sg in enumerate(ok):
        for ci, k in sg.members:
            cv = new_curves.get(ci)
            if cv is None:
                src = animation.channels[ci].curve
                cv = new_curves[ci] = _time_handles_copy(src) if table_only else _deep_copy(src)
            hk = cv.times[k + 1] - cv.times[k]
            cv.out_dt[k] = a[i] * hk
            cv.in_dt[k + 1] = -c[i] * hk
    if table_only:
        return Animation(animation.name, [replace(ch, curve=new_curves[i]) if i in new_curves else ch
                                          for i, ch in enumerate(animation.channels)])
    for cv in new_curves.values():
        inner = np.arange(1, cv.n_keys - 1)
        if inner.size:
            bez = (cv.interp[inner - 1] == Interp.BEZIER) & (cv.interp[inner] == Interp.BEZIER)
            si, so = cv.in_slopes()[inner], cv.out_slopes()[inner]
            still = np.all(np.isclose(si, so, rtol=1e-9, atol=1e-12), axis=1)
            cv.joined[inner[bez & ~still]] = False
        if "hermite" in cv.meta:
            cv.meta["hermite"] = cv.is_hermite()
        cv.validate()
    return Animation(animation.name, [replace(ch, curve=new_curves[i]) if i in new_curves else ch
                                      for i, ch in enumerate(animation.channels)])


def ease_animation(
    scene: Scene,
    animation: Animation,
    target: Target,
    view: View,
    timing: TimingPath,
    offset: float,
    *,
    window: float = WINDOW,
    measure: bool = True,
    keep_hermite: bool = True,
) -> EaseResult:
    """Set handle time offsets so the speed at each key follows the take's.

    Parameters
    ----------
    scene, animation, target
        A retimed animation (:attr:`retime.retime.RetimeResult.scene` and
        ``.animation``); never modified.
    view : View
        The view the take was performed in (screen speeds are compared in it).
    timing : TimingPath
        The take (:attr:`retime.retime.RetimeResult.timing`).
    offset : float
        New animation time minus performance time, seconds
        (:attr:`retime.retime.RetimeResult.offset`).
    window : float
        How long a stretch of the take, seconds, gives its speed on each
        side of a key.
    measure : bool
        Measure the deviation of the eased path from the un-eased one.
    keep_hermite : bool
        Keep curves read from glTF ``CUBICSPLINE`` samplers Hermite (a glTF
        file could not hold eased handles): their spans ease by exact splits
        instead (:mod:`retime.subdivide`).  False when the result is saved as
        a perftime scene, which holds 2-D handles: such curves then ease like
        any Bézier curve (and are no longer Hermite).

    Returns
    -------
    EaseResult

    Raises
    ------
    RetimeError
        No segment of the target's motion can ease (all ``LINEAR`` /
        ``STEP``, or out of step): the message says why.
    """
    if not window > 0:
        raise RetimeError(f"ease window {window!r}: expected a positive number of seconds")
    driving = scene.driving_channels(target, animation)
    chans = scene.target_channels(target, animation)
    index = {id(c): i for i, c in enumerate(animation.channels)}
    if not driving:
        raise RetimeError("the target is not animated: nothing to ease")
    K = np.unique(np.concatenate([c.curve.times for c in driving]))
    span = max(float(K[-1] - K[0]), 1e-300)
    tol = _TOL * span
    followers = [c for c in chans if all(c is not d for d in driving)]
    moving = {id(c): c.curve.active_segments() for c in driving}

    # per channel, for every span between key times at once: its segment there and what it allows
    mids = 0.5 * (K[:-1] + K[1:])
    lo_t, hi_t = K[:-1], K[1:]
    drv = [_span_facts(c.curve, mids, lo_t, hi_t, tol, keep_hermite) for c in driving]
    fol = [_span_facts(c.curve, mids, lo_t, hi_t, tol, keep_hermite) for c in followers]
    for p, c in enumerate(driving):
        mv = moving[id(c)]
        k = drv[p]["k"]
        drv[p]["act"] = [kk >= 0 and bool(mv[kk]) for kk in k]

    segments: list[Segment] = []
    for j in range(K.shape[0] - 1):
        t0, t1 = float(K[j]), float(K[j + 1])
        sg = Segment(t0, t1, "still")
        segments.append(sg)
        active = [p for p in range(len(driving)) if drv[p]["act"][j]]
        if not active:
            continue
        hand = None
        # glTF CUBICSPLINE: eased by splitting the span (with every channel keyed at its ends), not by handles
        herm = any(drv[p]["herm"] and drv[p]["bez"][j] for p in active)
        if herm:
            sg.status = "split" if all(drv[p]["aligned"][j] for p in active) else "out of step"
            if sg.status == "split":
                sg.members = [(index[id(driving[p])], drv[p]["k"][j]) for p in active]
                sg.members += [(index[id(c)], fol[q]["k"][j]) for q, c in enumerate(followers)
                               if fol[q]["k"][j] >= 0 and fol[q]["aligned"][j]]
            continue
        for p in active:
            fx = drv[p]
            if not fx["bez"][j]:
                sg.status = "linear"
                break
            if not fx["aligned"][j]:
                sg.status = "out of step"
                break
            ac = (fx["a"][j], fx["c"][j])
            if hand is None:
                hand = ac
            elif abs(ac[0] - hand[0]) > 1e-9 or abs(ac[1] - hand[1]) > 1e-9:
                sg.status = "out of step"
                break
        else:
            sg.status = "ok"
            sg.a, sg.c = hand
            sg.a_new, sg.c_new = hand
            sg.members = [(index[id(driving[p])], drv[p]["k"][j]) for p in active]
            for q, c in enumerate(followers):
                fx = fol[q]
                if fx["k"][j] >= 0 and fx["bez"][j] and not fx["herm"] and fx["aligned"][j]:
                    if abs(fx["a"][j] - hand[0]) <= 1e-9 and abs(fx["c"][j] - hand[1]) <= 1e-9:
                        sg.members.append((index[id(c)], fx["k"][j]))
    ok = [s for s in segments if s.status == "ok"]
    to_split = [s for s in segments if s.status == "split"]
    if not ok and not to_split:
        why = sorted({s.status for s in segments if s.status != "still"})
        reasons = {
            "linear": "its keys are LINEAR or STEP, which have no handles to ease with",
            "out of step": "the channels moving it do not share key times and handles",
        }
        raise RetimeError("--ease: no key of the target can ease: " + "; ".join(reasons[w] for w in why or ["linear"]))
    keys = {float(t): KeyEase(float(t)) for t in K}
    new_anim = animation
    split_dev = None
    if ok:
        new_anim, ok_dev = _ease_by_handles(scene, animation, target, view, timing, offset, ok, keys, window,
                                            measure)
    notes = []
    if to_split:
        from retime.subdivide import ease_by_splits

        new_anim, split_dev, split_notes = ease_by_splits(
            scene, animation, new_anim, target, view, timing, offset, to_split, keys, window, measure,
            lambda spans: _speed_table(scene, animation, target, view, timing, offset, spans, window))
    new_channels_all = new_anim.channels
    new_scene = replace(scene, animations=[new_anim if a is animation else a for a in scene.animations],
                        meta=dict(scene.meta))
    by_id = {id(c): new_channels_all[i] for i, c in enumerate(animation.channels)}
    channels = [by_id[id(c)] for c in chans]
    limited = sum((k.status_in == "limited") + (k.status_out == "limited") for k in keys.values())
    for sg in segments:
        if sg.status in ("ok", "split"):
            continue
        for t, side in ((sg.t0, "out"), (sg.t1, "in")):
            kk = keys[sg.t0 if side == "out" else sg.t1]
            setattr(kk, f"status_{side}", sg.status)

    n_eased = sum((k.status_in in ("eased", "limited")) + (k.status_out in ("eased", "limited")) for k in keys.values())
    notes.insert(0, f"ease: {n_eased} key side(s) eased toward the take's speed over {window * 1000:g} ms; only "
                    "handle time offsets changed" + (" and CUBICSPLINE spans were split exactly" if to_split else "")
                 + ", so the path is the same")
    if limited:
        notes.append(f"ease: {limited} of them limited by their handles, more than 5% off the take's speed (a key "
                     "slows down at most until its handle spans its segment; the path's tangent there sets the rest)")
    if to_split:
        notes.extend(split_notes)
    for status, what in (("linear", "LINEAR keys (no handles)"),
                         ("out of step", "keys where the channels moving the target do not share key times and "
                                         "handles")):
        n = sum(s.status == status for s in segments)
        if n:
            notes.append(f"ease: {n} segment(s) left as they are: {what}")

    deviation: dict = {"measured": measure}
    if measure:
        parts = ([ok_dev] if ok else []) + ([split_dev] if to_split and split_dev is not None else [])
        new = np.concatenate([p[0] for p in parts]) if parts else np.zeros((0, 3))
        ref = np.concatenate([p[1] for p in parts]) if parts else np.zeros((0, 3))
        deviation.update(
            max_world=float(np.max(np.linalg.norm(new - ref, axis=1))) if new.size else 0.0,
            max_pixels=float(np.max(np.linalg.norm(view.project(new) - view.project(ref), axis=1))) if new.size else 0.0,
            samples=int(new.shape[0]),
            meaning="largest distance, over eased segments (the others are unchanged), between the path at a "
                    "curve parameter before easing and the eased animation at the time it reaches it",
        )
    return EaseResult(new_scene, new_anim, channels, segments, [keys[float(t)] for t in K], notes, deviation)


@dataclass
class SpeedTable:
    """The speeds of some spans now and as the take wants them (:func:`_speed_table`), one row per span.

    Attributes
    ----------
    t0s, t1s, h, W, f : ndarray, shape (k,)
        Span ends and length, window (seconds) and window / length.
    world_tab : ndarray, shape (k * m, 3)
        The path at the table's parameters (``_TABLE``, m of them) with third-length time handles.
    arc, tab : ndarray, shape (k, m)
        Screen arc from the span's start at each parameter, pixels; the parameters.
    L : ndarray, shape (k,)
        Each span's screen length, pixels.
    want, before, valid : ndarray, shape (k, 2)
        The take's scaled speed leaving the first key and reaching the second, px/s; the animation's now;
        whether the take gives a speed there.
    s_out, s_in : ndarray, shape (k,)
        Parameters where the path has come the wanted arc from (to) the key.
    """

    t0s: np.ndarray
    t1s: np.ndarray
    h: np.ndarray
    W: np.ndarray
    f: np.ndarray
    world_tab: np.ndarray
    arc: np.ndarray
    tab: np.ndarray
    L: np.ndarray
    want: np.ndarray
    before: np.ndarray
    valid: np.ndarray
    s_out: np.ndarray
    s_in: np.ndarray

    def arc_at(self, s_: np.ndarray) -> np.ndarray:
        """Arc at parameters ``s_`` (one or two per row), pixels."""
        return _rows_interp(s_, self.tab, self.arc)


def _speed_table(scene: Scene, animation: Animation, target: Target, view: View, timing: TimingPath, offset: float,
                 spans: list[Segment], window: float) -> SpeedTable:
    """Each span's arc against its Bézier parameter, the take's wanted speeds, and the parameters they reach."""
    n_ok = len(spans)
    ok = spans
    # each eased segment's arc length on screen against its Bezier parameter (fixed by its value handles)
    t0s = np.array([sg.t0 for sg in ok])
    t1s = np.array([sg.t1 for sg in ok])
    h = t1s - t0s
    a0 = np.array([sg.a for sg in ok])
    c0 = np.array([sg.c for sg in ok])
    # (evaluated on a copy whose eased segments have handles a third long: there time is the parameter)
    thirds = _with_handles(animation, ok, np.full(n_ok, 1 / 3), np.full(n_ok, 1 / 3), table_only=True)
    q = t0s[:, None] + h[:, None] * _TABLE[None, :]
    world_tab = scene.world_points(target, q.reshape(-1), thirds)
    scr = view.project(world_tab).reshape(n_ok, _TABLE.shape[0], 2)
    arc = np.concatenate([np.zeros((n_ok, 1)), np.cumsum(np.linalg.norm(np.diff(scr, axis=1), axis=2), axis=1)],
                         axis=1)
    L = arc[:, -1]
    # the take's mean speed over the window beside each key, scaled to the path segment by segment
    W = np.minimum(window, 0.5 * h)
    T0, T1 = t0s - offset, t1s - offset
    take_arc = np.interp(T1, timing.t, timing.arc) - np.interp(T0, timing.t, timing.arc)
    with np.errstate(divide="ignore", invalid="ignore"):
        scale = np.where(take_arc > 1e-9 * max(float(timing.arc[-1]), 1e-300), L / take_arc, np.nan)
    want = np.column_stack([take_speed(timing, T0, "out", W), take_speed(timing, T1, "in", W)]) * scale[:, None]
    # the speeds now: the parameter reached after (before) W seconds, and the arc to it
    f = W / h
    X0 = _bezier_time(a0[:, None], c0[:, None], _TABLE[None, :])  # (k, m), increasing along rows
    tab = np.broadcast_to(_TABLE, X0.shape)
    s_w = _rows_interp(np.column_stack([f, 1 - f]), X0, tab)
    arc_w = _rows_interp(s_w, tab, arc)  # the arc from the segment's start to where each window ends now
    before = np.column_stack([arc_w[:, 0], L - arc_w[:, 1]]) / W[:, None]
    valid = np.isfinite(want) & (L[:, None] > 0)
    # the parameters the windows should reach: where the path has come the wanted arc from (to) the key
    eps = 1e-6
    go = np.where(valid[:, 0], np.clip(want[:, 0] * W, eps * L, (1 - eps) * L), arc_w[:, 0])
    come = np.where(valid[:, 1], np.clip(L - want[:, 1] * W, eps * L, (1 - eps) * L), arc_w[:, 1])
    arc_n = arc + 1e-9 * L[:, None] * _TABLE[None, :]  # strictly increasing where a value handle is flat
    s_oi = _rows_interp(np.column_stack([go, come]), arc_n, tab)
    return SpeedTable(t0s, t1s, h, W, f, world_tab, arc, tab, L, want, before, valid, s_oi[:, 0], s_oi[:, 1])


def _ease_by_handles(scene: Scene, animation: Animation, target: Target, view: View, timing: TimingPath,
                     offset: float, ok: list[Segment], keys: dict[float, KeyEase], window: float, measure: bool,
                     ) -> tuple[Animation, tuple[np.ndarray, np.ndarray] | None]:
    """Ease the Bézier spans ``ok`` through their handles' time offsets; the keys' speeds filled in.

    Returns
    -------
    new_anim : Animation
    deviation : (new, ref) arrays of shape (p, 3), or None without ``measure``
        The eased path where each deviation sample's parameter is reached, and the path at it before.
    """
    n_ok = len(ok)
    st = _speed_table(scene, animation, target, view, timing, offset, ok, window)
    t0s, t1s, h, W, f, tab, L = st.t0s, st.t1s, st.h, st.W, st.f, st.tab, st.L
    want, before, valid = st.want, st.before, st.valid
    arc_at = st.arc_at
    a, c, _ = _solve_handles(st.s_out, st.s_in, f)
    for i, sg in enumerate(ok):
        if valid[i].any():
            sg.a_new, sg.c_new = float(a[i]), float(c[i])
        for j, (side, t) in enumerate((("out", sg.t0), ("in", sg.t1))):
            kk = keys[float(t)]
            setattr(kk, f"before_{side}", float(before[i, j]))
            setattr(kk, f"wanted_{side}", float(want[i, j]))
            setattr(kk, f"status_{side}", "eased" if valid[i, j] else "no take")

    # the new curves
    new_anim = _with_handles(animation, ok, np.array([sg.a_new for sg in ok]), np.array([sg.c_new for sg in ok]))
    new_scene = replace(scene, animations=[new_anim if a is animation else a for a in scene.animations],
                        meta=dict(scene.meta))

    # the speeds after, and whether each reached what was wanted
    a1 = np.array([sg.a_new for sg in ok])[:, None]
    c1 = np.array([sg.c_new for sg in ok])[:, None]
    if measure:
        # measured afresh on the eased animation, in its own time: the windows, and (for the deviation)
        # every 6th tabulated parameter (17 per segment, both ends included)
        lam = np.linspace(0.0, 1.0, 7)
        qq = np.stack([t0s[:, None] + W[:, None] * lam, t1s[:, None] - W[:, None] * lam[::-1]], axis=1)
        q_dev = (t0s[:, None] + h[:, None] * _bezier_time(a1, c1, _TABLE[None, ::6])).reshape(-1)
        w_new = new_scene.world_points(target, np.concatenate([qq.reshape(-1), q_dev]), new_anim)
        pp = view.project(w_new[:qq.size]).reshape(qq.shape + (2,))
        after = np.sum(np.linalg.norm(np.diff(pp, axis=2), axis=3), axis=2) / W[:, None]
    else:
        # predicted from the table: the parameter the new handles reach after (before) W seconds
        X1 = _bezier_time(a1, c1, _TABLE[None, :])
        arc1 = arc_at(_rows_interp(np.column_stack([f, 1 - f]), X1, tab))
        after = np.column_stack([arc1[:, 0], L - arc1[:, 1]]) / W[:, None]
    for i, sg in enumerate(ok):
        for j, (side, t) in enumerate((("out", sg.t0), ("in", sg.t1))):
            kk = keys[float(t)]
            setattr(kk, f"after_{side}", float(after[i, j]))
            if valid[i, j]:  # met (to 5 %) or not, as measured on the eased animation
                met = abs(after[i, j] - want[i, j]) <= 0.05 * want[i, j] + 1e-9 * before[i, j]
                setattr(kk, f"status_{side}", "eased" if met else "limited")
    if not measure:
        return new_anim, None
    ref = st.world_tab.reshape(n_ok, _TABLE.shape[0], 3)[:, ::6].reshape(-1, 3)
    return new_anim, (w_new[qq.size:], ref)
