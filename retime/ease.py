"""Ease from the performer's speed: handle time offsets set so the speed at each key follows the take's.

After retiming, every key is where the performance puts it, but the speed
with which the animation enters and leaves a key is whatever the old
tangents give.  A take that slows to a stop into a key asks for an
ease-in there; one that leaves fast asks for no ease-out.

**Only time offsets change.**  A Bézier segment with 2-D handles is
``(t(s), v(s))`` for ``s`` in [0, 1]; its value path ``v(s)`` depends on
the value offsets alone, so changing the time offsets ``out_dt`` /
``in_dt`` re-parametrises the segment in time and leaves the path exactly
as it was.  The screen speed leaving key ``i`` is
``|d screen / ds| / (dt / ds)`` at ``s = 0``, and ``dt/ds(0) = 3 out_dt``:
the speed is inversely proportional to the handle's time offset.  So the
handle that gives a target speed is ``out_dt * current / target`` (and
likewise ``in_dt`` for the speed entering).

**What limits it.**  The time offsets of a segment's two handles must fit
in the segment (``out_dt_i - in_dt_{i+1} <= h``), so a key can slow down
only so far: with the handle a third of the segment long (glTF, auto
tangents) at most about 3 times, less when the other end of the segment
wants a long handle too.  A key whose value handle is flat (the path has no
tangent there, the target already arrives at rest) needs nothing.  Such
keys are reported as ``limited`` or ``at rest``.

**What cannot ease.**

* ``LINEAR`` and ``STEP`` segments: no handles (``linear``).
* glTF ``CUBICSPLINE`` curves (``hermite``): Hermite in uniform time, so
  the time offsets must stay a third of the segment for the file to hold
  them; easing would need an exact split of the segment, which is not done.
* A segment in which several driving channels move but do not share its
  key times and normalised handles (``out of step``): changing one
  channel's timing inside the segment would move the path.

Channels of the target that do not move it (its own rotation, say) are
eased with the segment when they share its keys and handles, so they stay
in step with the motion; otherwise they are left as they are.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from retime.camera import View
from retime.curves import Curve, Interp, solve_bezier_time
from retime.errors import RetimeError
from retime.paths import TimingPath, arc_length
from retime.scene import Animation, Channel, Scene, Target

#: time offset bounds of an eased handle, as a fraction of its segment
MIN_HANDLE = 0.02
MAX_HANDLE = 0.98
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
        ``ok`` (eased), ``still`` (no driving channel moves in it),
        ``linear``, ``hermite``, ``out of step``.
    a, c : float
        Normalised time offsets ``out_dt / h`` and ``-in_dt / h`` before.
    a_new, c_new : float
        After (equal to ``a``, ``c`` unless eased).
    members : list of (int, int)
        (channel index in the animation, segment index in its curve) of
        every curve whose handles were set.
    """

    t0: float
    t1: float
    status: str
    a: float = 1 / 3
    c: float = 1 / 3
    a_new: float = 1 / 3
    c_new: float = 1 / 3
    members: list[tuple[int, int]] = field(default_factory=list)


@dataclass
class KeyEase:
    """The speed at one key time, screen pixels per second, on each side.

    ``before`` and ``after`` are the animation's one-sided speeds before
    and after easing, ``wanted`` the take's (scaled to the path); NaN on a
    side that was not eased.  ``status`` per side: ``eased``, ``limited``
    (the handle could not reach the wanted speed), ``at rest``, or the
    segment's status (``linear``, ``hermite``, ...).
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
    reached at ``t0 + h X_{a', 1-c'}(s)``.
    """
    tt = np.atleast_1d(np.asarray(t, dtype=np.float64)).copy()
    out = tt.copy()
    for sg in segments:
        if sg.status != "ok":
            continue
        m = (tt > sg.t0) & (tt < sg.t1)
        if not np.any(m):
            continue
        h = sg.t1 - sg.t0
        u = (tt[m] - sg.t0) / h
        k = u.shape[0]
        s = solve_bezier_time(np.full(k, sg.a), np.full(k, 1 - sg.c), u)
        a2, b2 = sg.a_new, 1 - sg.c_new
        w = 1 - s
        out[m] = sg.t0 + h * (3 * a2 * s * w * w + 3 * b2 * s * s * w + s * s * s)
    return out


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
    window : float
        Seconds.

    Returns
    -------
    ndarray, shape (m,)
        Mean speed over the window (arc of the lightly smoothed take / time);
        NaN where the window is empty.
    """
    T = np.asarray(T, dtype=np.float64)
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


def _normalised(c: Curve, k: int) -> tuple[float, float]:
    h = c.times[k + 1] - c.times[k]
    return float(c.out_dt[k] / h), float(-c.in_dt[k + 1] / h)


def _window_points(ok: list[Segment], a: np.ndarray, c: np.ndarray, W: np.ndarray, n: int) -> np.ndarray:
    """Times, in the un-eased animation, of ``n`` points spread over each segment's first and last ``W`` seconds.

    With handle fractions ``a``, ``c`` a segment reaches Bézier parameter
    ``s`` at ``t0 + h X_{a,1-c}(s)``; the window ``[t0, t0 + W]`` is
    ``s`` in ``[0, s_out]`` with ``X(s_out) = W / h`` (and ``[s_in, 1]``
    at the end).  The same parameters are reached in the un-eased
    animation at ``t0 + h X_{a0,1-c0}(s)``, which is where the points are
    evaluated.

    Returns
    -------
    ndarray, shape (k, 2, n)
        Seconds of the un-eased animation: ``[:, 0]`` the window leaving
        ``t0``, ``[:, 1]`` the window entering ``t1``.
    """
    k = len(ok)
    t0 = np.array([sg.t0 for sg in ok])
    h = np.array([sg.t1 - sg.t0 for sg in ok])
    a0 = np.array([sg.a for sg in ok])
    c0 = np.array([sg.c for sg in ok])
    f = W / h
    s_out = solve_bezier_time(a, 1 - c, f)
    s_in = solve_bezier_time(a, 1 - c, 1 - f)
    lam = np.linspace(0.0, 1.0, n)
    s = np.stack([s_out[:, None] * lam, s_in[:, None] + (1 - s_in[:, None]) * lam], axis=1)  # (k, 2, n)
    A0 = np.broadcast_to(a0[:, None, None], s.shape)
    B0 = 1 - np.broadcast_to(c0[:, None, None], s.shape)
    w = 1 - s
    X = 3 * A0 * s * w * w + 3 * B0 * s * s * w + s ** 3
    return t0[:, None, None] + h[:, None, None] * X


def _window_speeds(scene: Scene, animation: Animation, target: Target, view: View, ok: list[Segment],
                   a: np.ndarray, c: np.ndarray, W: np.ndarray, n: int = 12) -> np.ndarray:
    """Mean screen speed (pixels/s) over each segment's first and last ``W`` seconds with handles ``a``, ``c``.

    Returns
    -------
    ndarray, shape (k, 2)
        Leaving ``t0`` and entering ``t1``.
    """
    q = _window_points(ok, a, c, W, n)
    p = view.project(scene.world_points(target, q.reshape(-1), animation)).reshape(q.shape + (2,))
    arc = np.sum(np.linalg.norm(np.diff(p, axis=2), axis=3), axis=2)
    return arc / W[:, None]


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

    Returns
    -------
    EaseResult

    Raises
    ------
    RetimeError
        No segment of the target's motion can ease (all ``LINEAR`` /
        ``STEP``, glTF ``CUBICSPLINE``, or out of step): the message says
        why.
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

    segments: list[Segment] = []
    for j in range(K.shape[0] - 1):
        t0, t1 = float(K[j]), float(K[j + 1])
        mid = 0.5 * (t0 + t1)
        sg = Segment(t0, t1, "still")
        segments.append(sg)
        active = []
        for c in driving:
            k = _segment_of(c.curve, mid)
            if k >= 0 and c.curve.active_segments()[k]:
                active.append((c, k))
        if not active:
            continue
        hand = None
        for c, k in active:
            cv = c.curve
            if cv.interp[k] != Interp.BEZIER:
                sg.status = "linear"
                break
            if "hermite" in cv.meta:
                sg.status = "hermite"
                break
            if abs(cv.times[k] - t0) > tol or abs(cv.times[k + 1] - t1) > tol:
                sg.status = "out of step"
                break
            ac = _normalised(cv, k)
            if hand is None:
                hand = ac
            elif abs(ac[0] - hand[0]) > 1e-9 or abs(ac[1] - hand[1]) > 1e-9:
                sg.status = "out of step"
                break
        else:
            sg.status = "ok"
            sg.a, sg.c = hand
            sg.a_new, sg.c_new = hand
            sg.members = [(index[id(c)], k) for c, k in active]
            for c in followers:
                k = _segment_of(c.curve, mid)
                cv = c.curve
                if (k >= 0 and cv.interp[k] == Interp.BEZIER and "hermite" not in cv.meta
                        and abs(cv.times[k] - t0) <= tol and abs(cv.times[k + 1] - t1) <= tol):
                    ac = _normalised(cv, k)
                    if abs(ac[0] - hand[0]) <= 1e-9 and abs(ac[1] - hand[1]) <= 1e-9:
                        sg.members.append((index[id(c)], k))
    ok = [s for s in segments if s.status == "ok"]
    if not ok:
        why = sorted({s.status for s in segments if s.status != "still"})
        reasons = {
            "linear": "its keys are LINEAR or STEP, which have no handles to ease with",
            "hermite": "its curves are glTF CUBICSPLINE, whose tangents must stay a third of each segment "
                       "(easing them would need a split of the segments, not done)",
            "out of step": "the channels moving it do not share key times and handles",
        }
        raise RetimeError("--ease: no key of the target can ease: " + "; ".join(reasons[w] for w in why or ["linear"]))

    # the take's mean speed over the window next to each key, scaled to the path segment by segment
    n_ok = len(ok)
    h = np.array([sg.t1 - sg.t0 for sg in ok])
    W = np.minimum(window, 0.5 * h)
    T0 = np.array([sg.t0 for sg in ok]) - offset
    T1 = np.array([sg.t1 for sg in ok]) - offset
    take_arc = np.interp(T1, timing.t, timing.arc) - np.interp(T0, timing.t, timing.arc)
    dense = np.concatenate([np.linspace(sg.t0, sg.t1, 64) for sg in ok])
    scr = view.project(scene.world_points(target, dense, animation)).reshape(n_ok, 64, 2)
    path_arc = np.sum(np.linalg.norm(np.diff(scr, axis=1), axis=2), axis=1)
    with np.errstate(divide="ignore", invalid="ignore"):
        scale = np.where(take_arc > 1e-9 * max(float(timing.arc[-1]), 1e-300), path_arc / take_arc, np.nan)
    want = np.empty((n_ok, 2))
    for j, (side, T) in enumerate((("out", T0), ("in", T1))):
        want[:, j] = np.array([take_speed(timing, T[i:i + 1], side, W[i])[0] for i in range(n_ok)]) * scale
    a0 = np.array([sg.a for sg in ok])
    c0 = np.array([sg.c for sg in ok])
    before = _window_speeds(scene, animation, target, view, ok, a0, c0, W)
    valid = np.isfinite(want) & (before > 0)
    # fixed point: a window's mean speed falls as its handle grows (about as 1 / handle)
    a, c = a0.copy(), c0.copy()
    cur = before
    for _ in range(30):
        with np.errstate(divide="ignore", invalid="ignore"):
            ratio = np.where(valid & (cur > 0), cur / np.maximum(want, 1e-300), 1.0)
        ratio = np.clip(ratio, 1e-3, 1e3) ** 0.8
        a_n = np.clip(a * ratio[:, 0], MIN_HANDLE, MAX_HANDLE)
        c_n = np.clip(c * ratio[:, 1], MIN_HANDLE, MAX_HANDLE)
        tot = a_n + c_n
        over = tot > MAX_SPAN
        a_n[over] *= MAX_SPAN / tot[over]
        c_n[over] *= MAX_SPAN / tot[over]
        done = np.max(np.abs(a_n - a) + np.abs(c_n - c)) < 1e-6
        a, c = a_n, c_n
        cur = _window_speeds(scene, animation, target, view, ok, a, c, W)
        if done:
            break
    keys = {float(t): KeyEase(float(t)) for t in K}
    for i, sg in enumerate(ok):
        sg.a_new, sg.c_new = float(a[i]), float(c[i])
        for j, (side, t) in enumerate((("out", sg.t0), ("in", sg.t1))):
            kk = keys[float(t)]
            setattr(kk, f"before_{side}", float(before[i, j]))
            setattr(kk, f"wanted_{side}", float(want[i, j]))
            if not valid[i, j]:
                setattr(kk, f"status_{side}", "at rest" if before[i, j] <= 0 else "no take")
                continue
            off = abs(cur[i, j] - want[i, j]) > 0.05 * want[i, j] + 1e-9 * before[i, j]
            setattr(kk, f"status_{side}", "limited" if off else "eased")

    # the new curves
    new_curves: dict[int, Curve] = {}
    for sg in ok:
        for ci, k in sg.members:
            cv = new_curves.get(ci)
            if cv is None:
                cv = new_curves[ci] = animation.channels[ci].curve.copy()
            h = cv.times[k + 1] - cv.times[k]
            cv.out_dt[k] = sg.a_new * h
            cv.in_dt[k + 1] = -sg.c_new * h
    for cv in new_curves.values():
        inner = np.arange(1, cv.n_keys - 1)
        if inner.size:
            bez_in = cv.interp[inner - 1] == Interp.BEZIER
            bez_out = cv.interp[inner] == Interp.BEZIER
            si, so = cv.in_slopes()[inner], cv.out_slopes()[inner]
            still = np.all(np.isclose(si, so, rtol=1e-9, atol=1e-12), axis=1)
            cv.joined[inner[bez_in & bez_out & ~still]] = False
        cv.validate()
    from dataclasses import replace

    new_channels_all = [replace(c, curve=new_curves[i]) if i in new_curves else c
                        for i, c in enumerate(animation.channels)]
    new_anim = Animation(animation.name, new_channels_all)
    new_scene = replace(scene, animations=[new_anim if a is animation else a for a in scene.animations],
                        meta=dict(scene.meta))
    by_id = {id(c): new_channels_all[i] for i, c in enumerate(animation.channels)}
    channels = [by_id[id(c)] for c in chans]

    # the speeds after, and whether each reached what was wanted
    # measured afresh on the eased animation, in its own time
    lam = np.linspace(0.0, 1.0, 12)
    t0s = np.array([sg.t0 for sg in ok])
    t1s = np.array([sg.t1 for sg in ok])
    q = np.stack([t0s[:, None] + W[:, None] * lam, t1s[:, None] - W[:, None] * lam[::-1]], axis=1)
    p = view.project(new_scene.world_points(target, q.reshape(-1), new_anim)).reshape(q.shape + (2,))
    after = np.sum(np.linalg.norm(np.diff(p, axis=2), axis=3), axis=2) / W[:, None]
    for i, sg in enumerate(ok):
        keys[float(sg.t0)].after_out = float(after[i, 0])
        keys[float(sg.t1)].after_in = float(after[i, 1])
    limited = sum((k.status_in == "limited") + (k.status_out == "limited") for k in keys.values())
    for sg in segments:
        if sg.status == "ok":
            continue
        for t, side in ((sg.t0, "out"), (sg.t1, "in")):
            kk = keys[sg.t0 if side == "out" else sg.t1]
            setattr(kk, f"status_{side}", sg.status)

    notes = []
    n_eased = sum((k.status_in in ("eased", "limited")) + (k.status_out in ("eased", "limited")) for k in keys.values())
    notes.append(f"ease: {n_eased} key side(s) eased to the take's speed over {window * 1000:g} ms; only handle "
                 "time offsets changed, so the path is the same")
    if limited:
        notes.append(f"ease: {limited} key side(s) limited by their handles (a key slows down at most until its "
                     "handle spans its segment; the path's tangent there sets the rest)")
    for status, what in (("linear", "LINEAR keys (no handles)"),
                         ("hermite", "glTF CUBICSPLINE keys (tangents fixed at a third of the segment; easing "
                                     "would need a segment split, not done)"),
                         ("out of step", "keys where the channels moving the target do not share key times and "
                                         "handles")):
        n = sum(s.status == status for s in segments)
        if n:
            notes.append(f"ease: {n} segment(s) left as they are: {what}")

    deviation: dict = {"measured": measure}
    if measure:
        t = np.linspace(float(K[0]), float(K[-1]), 4001)
        old = scene.world_points(target, t, animation)
        new = new_scene.world_points(target, ease_time_map(segments, t), new_anim)
        deviation.update(
            max_world=float(np.max(np.linalg.norm(new - old, axis=1))),
            max_pixels=float(np.max(np.linalg.norm(view.project(new) - view.project(old), axis=1))),
            meaning="largest distance between the animation before easing at t and after easing when it reaches "
                    "the same curve parameter",
        )
    return EaseResult(new_scene, new_anim, channels, segments, [keys[float(t)] for t in K], notes, deviation)
