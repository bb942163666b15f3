"""Exact subdivision of curve segments, and easing glTF ``CUBICSPLINE`` keys by it.

A glTF ``CUBICSPLINE`` segment is a cubic Hermite curve in *uniform* time:
its Bézier time handles must stay a third of the segment, so the speed
profile inside it cannot change without changing its shape.  What can
change is where its keys are: splitting a segment at a curve parameter
``s`` (de Casteljau) gives two cubic pieces that trace exactly the same
values, and each piece is again Hermite in uniform time over its own span.
Moving the new key from ``t0 + s h`` to another time ``T`` then
re-parametrises the two pieces linearly, each on its own, and the path
stays the same to rounding.  :func:`split_spans` uses this to ease: a side
of a segment whose speed misses the take's gets a key at the parameter the
take reaches ``W`` seconds from the end key, placed ``W`` seconds from it,
so the window beside the key is covered at the take's mean speed.

Channels keyed at the same times as the split segment (a colour keyed with
the motion, a rotation on the same key times) are split at the same old
time and moved to the same new time, so they stay in step: ``LINEAR`` and
``STEP`` segments split exactly too (a linear or held value at the cut).
"""

from __future__ import annotations

import numpy as np

from retime.curves import Curve, Interp, TangentMode, slerp, solve_bezier_time
from retime.errors import CurveError

#: meta key of a curve's inserted keys (indices, sorted): a file format keeps the others' values as they were
INSERTED = "inserted_keys"


def split_curve(curve: Curve, at: np.ndarray) -> Curve:
    """A copy of ``curve`` with keys inserted at times ``at``, the curve unchanged (exact subdivision).

    Parameters
    ----------
    curve : Curve
    at : array_like, shape (k,)
        Seconds, each strictly inside a segment (not at a key), distinct.

    Returns
    -------
    Curve
        ``n + k`` keys.  A Bézier segment is cut by de Casteljau at the
        parameter its time curve reaches at ``at`` (so a Hermite segment
        gives two Hermite pieces); a ``LINEAR`` one gets the interpolated
        value (slerp for quaternions), a ``STEP`` one the held value.  The
        new keys are ``FIXED``; ``meta[INSERTED]`` lists every inserted key's
        index (earlier insertions renumbered).

    Raises
    ------
    CurveError
        A time outside the keys' interior or at a key.
    """
    out = curve.copy()
    for tau in sorted(float(x) for x in np.atleast_1d(np.asarray(at, dtype=np.float64))):
        out = _split_one(out, tau)
    return out


def _split_one(c: Curve, tau: float) -> Curve:
    t = c.times
    n = c.n_keys
    if n < 2 or not (t[0] < tau < t[-1]) or np.any(t == tau):
        raise CurveError(f"split_curve: {tau!r} s is not strictly inside a segment of the curve's keys")
    k = int(np.searchsorted(t, tau, side="right") - 1)
    h = t[k + 1] - t[k]
    kind = Interp(int(c.interp[k]))
    d = c.dim
    if kind == Interp.BEZIER:
        a = np.array([c.out_dt[k] / h])
        b = np.array([1.0 + c.in_dt[k + 1] / h])
        s = float(solve_bezier_time(a, b, np.array([(tau - t[k]) / h]))[0])
        P0 = np.concatenate([[t[k]], c.values[k]])
        P1 = P0 + np.concatenate([[c.out_dt[k]], c.out_dv[k]])
        P3 = np.concatenate([[t[k + 1]], c.values[k + 1]])
        P2 = P3 + np.concatenate([[c.in_dt[k + 1]], c.in_dv[k + 1]])
        Q0, Q1, Q2 = P0 + s * (P1 - P0), P1 + s * (P2 - P1), P2 + s * (P3 - P2)
        R0, R1 = Q0 + s * (Q1 - Q0), Q1 + s * (Q2 - Q1)
        S = R0 + s * (R1 - R0)
        new_t, new_v = float(S[0]), S[1:]
        key_out = (Q0 - P0)          # key k's new out handle
        mid_in, mid_out = (R0 - S), (R1 - S)
        nxt_in = (Q2 - P3)           # key k+1's new in handle
    else:
        new_t = tau
        u = (tau - t[k]) / h
        if kind == Interp.STEP:
            new_v = c.values[k].copy()
        elif c.kind == "quaternion":
            new_v = slerp(c.values[k][None, :], c.values[k + 1][None, :], np.array([u]))[0]
        else:
            new_v = c.values[k] + u * (c.values[k + 1] - c.values[k])
        hl, hr = new_t - t[k], t[k + 1] - new_t
        key_out = np.concatenate([[hl / 3], np.zeros(d)])
        mid_in = np.concatenate([[-hl / 3], np.zeros(d)])
        mid_out = np.concatenate([[hr / 3], np.zeros(d)])
        nxt_in = np.concatenate([[-hr / 3], np.zeros(d)])
    if not (t[k] < new_t < t[k + 1]):
        raise CurveError(f"split_curve: the cut at {tau!r} s falls on a key to rounding; nothing to split")

    def ins(arr: np.ndarray, value) -> np.ndarray:
        return np.insert(arr, k + 1, value, axis=0)

    new = c.copy()
    new.times = ins(c.times, new_t)
    new.values = ins(c.values, new_v)
    new.interp = ins(c.interp, c.interp[k])
    new.mode = ins(c.mode, TangentMode.FIXED)
    new.joined = ins(c.joined, True)
    new.in_dt = ins(c.in_dt, mid_in[0])
    new.in_dv = ins(c.in_dv, mid_in[1:])
    new.out_dt = ins(c.out_dt, mid_out[0])
    new.out_dv = ins(c.out_dv, mid_out[1:])
    new.out_dt[k], new.out_dv[k] = key_out[0], key_out[1:]
    new.in_dt[k + 2], new.in_dv[k + 2] = nxt_in[0], nxt_in[1:]
    new.mode[k] = new.mode[k + 2] = TangentMode.FIXED
    before = [int(i) for i in c.meta.get(INSERTED, [])]
    new.meta[INSERTED] = sorted([i if i <= k else i + 1 for i in before] + [k + 1])
    if "hermite" in new.meta:
        new.meta["hermite"] = new.is_hermite(rtol=1e-7)
    new.validate()
    return new


def moved_split(curve: Curve, cuts: list[tuple[float, float]]) -> Curve:
    """``curve`` split at old times and its new keys moved: ``cuts`` is ``[(old time, new time), ...]``.

    The original keys keep their times; each piece between keys is
    re-parametrised linearly (:meth:`Curve.retimed`), so the values traced
    are the same.  New times must keep the keys in order.  ``meta[INSERTED]``
    lists the new keys and any inserted before.
    """
    if not cuts:
        return curve
    cuts = sorted(cuts)
    prior = [int(i) for i in curve.meta.get(INSERTED, [])]
    base = curve.copy()
    base.meta.pop(INSERTED, None)
    sp = split_curve(base, np.array([c[0] for c in cuts]))
    fresh = list(sp.meta[INSERTED])
    nt = sp.times.copy()
    for i, (_, new_t) in zip(fresh, cuts):
        nt[i] = new_t
    if not np.all(np.diff(nt) > 0):
        raise CurveError("moved_split: the new key times do not keep the keys in order")
    out, _ = sp.retimed(nt)
    kept = [j for j in range(out.n_keys) if j not in set(fresh)]  # old key i is now kept[i]
    out.meta[INSERTED] = sorted(fresh + [kept[i] for i in prior])
    if "hermite" in curve.meta:
        out.meta["hermite"] = out.is_hermite(rtol=1e-7)
    return out


def choose_cuts(s_out: float, s_in: float, miss_out: float, miss_in: float, t0: float, t1: float, w: float,
                gap: float = 1e-4) -> list[tuple[float, float, float]]:
    """Where to split a Hermite span: the sides whose speed misses the take's by more than 5 %.

    Parameters
    ----------
    s_out, s_in : float
        Parameters the take reaches ``w`` seconds after ``t0`` and before ``t1`` (at its speed there).
    miss_out, miss_in : float
        Relative misses ``|wanted - now| / wanted`` of each side (NaN: no take there).
    t0, t1 : float
        The span, seconds.
    w : float
        Window, seconds (at most half the span).
    gap : float
        Least time between keys, seconds.

    Returns
    -------
    list of (s, old time, new time)
        At most two cuts, in order.
    """
    h = t1 - t0
    cuts = []
    if np.isfinite(miss_out) and miss_out > 0.05 and 0 < s_out < 1 and w > gap:
        cuts.append((float(s_out), t0 + float(s_out) * h, t0 + w))
    if np.isfinite(miss_in) and miss_in > 0.05 and 0 < s_in < 1 and w > gap:
        cuts.append((float(s_in), t0 + float(s_in) * h, t1 - w))
    if len(cuts) == 2:
        (sa, _, ta), (sb, _, tb) = cuts
        if not (sa < sb and tb - ta >= gap):
            cuts = [cuts[0] if miss_out >= miss_in else cuts[1]]
    return cuts


def ease_by_splits(scene, animation, new_anim, target, view, timing, offset: float, spans: list, keys: dict,
                   window: float, measure: bool, table_fn):
    """Ease glTF ``CUBICSPLINE`` spans by exact subdivision (see the module docstring).

    Parameters
    ----------
    scene, animation, target
        The retimed scene and animation before easing (:func:`retime.ease.ease_animation`'s).
    new_anim : Animation
        ``animation`` with its Bézier spans already eased by their handles; split here.
    view, timing, offset
        As :func:`retime.ease.ease_animation` takes them.
    spans : list of retime.ease.Segment
        The spans to ease, status ``split``; their ``cuts`` are filled in.
    keys : dict of float to retime.ease.KeyEase
        Per key time; the sides of these spans are filled in.
    window : float
        Seconds.
    measure : bool
        Measure the speeds after, and the deviation, on the split animation (else predict the speeds).
    table_fn : callable
        ``spans -> retime.ease.SpeedTable``.

    Returns
    -------
    new_anim : Animation
    deviation : (new, ref) arrays of shape (p, 3), or None without ``measure``
    notes : list of str
    """
    from dataclasses import replace

    from retime.scene import Animation

    st = table_fn(spans)
    with np.errstate(divide="ignore", invalid="ignore"):
        miss = np.where(st.valid, np.abs(st.want - st.before) / st.want, np.nan)
    per_channel: dict[int, list[tuple[float, float]]] = {}
    for i, sg in enumerate(spans):
        sg.cuts = choose_cuts(float(st.s_out[i]), float(st.s_in[i]), float(miss[i, 0]), float(miss[i, 1]),
                              sg.t0, sg.t1, float(st.W[i]))
        for ci, _k in sg.members:
            per_channel.setdefault(ci, []).extend((c[1], c[2]) for c in sg.cuts)
        for j, (side, t) in enumerate((("out", sg.t0), ("in", sg.t1))):
            kk = keys[float(t)]
            setattr(kk, f"before_{side}", float(st.before[i, j]))
            setattr(kk, f"wanted_{side}", float(st.want[i, j]))
            setattr(kk, f"status_{side}", "eased" if st.valid[i, j] else "no take")
    chans = list(new_anim.channels)
    for ci, cuts in per_channel.items():
        if cuts:
            chans[ci] = replace(chans[ci], curve=moved_split(chans[ci].curve, cuts))
    out_anim = Animation(new_anim.name, chans)
    k = len(spans)
    W = st.W
    m = st.tab.shape[1]
    s_dev = st.tab[0, ::6]
    new_dev = np.array([_span_map(sg, sg.t0 + s_dev * (sg.t1 - sg.t0)) for sg in spans])  # (k, 17), seconds
    dev = None
    if measure:
        new_scene = replace(scene, animations=[out_anim if a is animation else a for a in scene.animations],
                            meta=dict(scene.meta))
        lam = np.linspace(0.0, 1.0, 7)
        qq = np.stack([st.t0s[:, None] + W[:, None] * lam, st.t1s[:, None] - W[:, None] * lam[::-1]], axis=1)
        w = new_scene.world_points(target, np.concatenate([qq.reshape(-1), new_dev.reshape(-1)]), out_anim)
        pp = view.project(w[:qq.size]).reshape(qq.shape + (2,))
        after = np.sum(np.linalg.norm(np.diff(pp, axis=2), axis=3), axis=2) / W[:, None]
        dev = (w[qq.size:], st.world_tab.reshape(k, m, 3)[:, ::6].reshape(-1, 3))
    else:
        # predicted: the parameter reached W seconds after (before) each key is the old time mapping there
        s_at = np.array([[(_span_unmap(sg, sg.t0 + W[i]) - sg.t0) / (sg.t1 - sg.t0),
                          (_span_unmap(sg, sg.t1 - W[i]) - sg.t0) / (sg.t1 - sg.t0)] for i, sg in enumerate(spans)])
        arc1 = st.arc_at(s_at)
        after = np.column_stack([arc1[:, 0], st.L - arc1[:, 1]]) / W[:, None]
    for i, sg in enumerate(spans):
        for j, (side, t) in enumerate((("out", sg.t0), ("in", sg.t1))):
            kk = keys[float(t)]
            setattr(kk, f"after_{side}", float(after[i, j]))
            if st.valid[i, j]:
                met = abs(after[i, j] - st.want[i, j]) <= 0.05 * st.want[i, j] + 1e-9 * st.before[i, j]
                setattr(kk, f"status_{side}", "eased" if met else "limited")
    n_cuts = sum(len(sg.cuts) for sg in spans)
    at = sorted(c[2] for sg in spans for c in sg.cuts)
    shown = ", ".join(f"{x:.4g}" for x in at[:6]) + (", ..." if len(at) > 6 else "")
    notes = [f"ease: {len(spans)} glTF CUBICSPLINE span(s) (Hermite in uniform time: their existing keys cannot ease "
             f"without moving the path) eased by {n_cuts} exact split(s)"
             + (f", a key inserted at {shown} s in each channel keyed with them" if n_cuts else
                " (none needed: the speeds already met the take's)")
             + "; the path is the same to rounding"]
    return out_anim, dev, notes


def _span_map(sg, t: np.ndarray) -> np.ndarray:
    """Old times in a split span to new ones (piecewise linear through its cuts)."""
    return np.interp(t, [sg.t0] + [c[1] for c in sg.cuts] + [sg.t1], [sg.t0] + [c[2] for c in sg.cuts] + [sg.t1])


def _span_unmap(sg, t: float) -> float:
    """New time in a split span to the old time reached then."""
    return float(np.interp(t, [sg.t0] + [c[2] for c in sg.cuts] + [sg.t1], [sg.t0] + [c[1] for c in sg.cuts] + [sg.t1]))
