"""Retiming (Terra & Metoyer 2007, §3.4): move keys in time to the performed timing.

The steps:

1. sample the target's motion path and project it (:mod:`retime.paths`);
2. put it into correspondence with the timing path (:mod:`retime.correspondence`);
3. build *anchors* — the two ends, the correspondences, and holds (spans
   where the target stands still) matched to the performer's dwells;
4. between anchors, map old time to new time by relative arc length: a
   motion-path point a fraction ``u`` of the way (in arc length) between two
   anchors gets the time at which the performer was the same fraction of the
   way between them;
5. evaluate that map at the key times and make a :class:`TimeWarp` of it;
6. move every key of every channel that drives the target to its warped
   time, scaling handle time offsets per segment so the path is unchanged.

**Exactness.**  Each retimed curve segment is an affine re-parametrisation
of the old one, so one curve's path never changes.  When several channels
drive the target with keys at different times (a parent rotating, a child
translating), the channels stay in step only if the warp is linear over
every segment in which some driving channel is changing; so a key time
strictly inside another driving channel's moving segment is not a knot of
the warp: it follows its neighbours linearly.  The path stays exactly the
same; such keys are listed as ``follows`` in the key table.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from typing import Callable

import numpy as np

from retime.camera import View
from retime.correspondence import DEFAULT_METHOD, Correspondence, correspond, feature_gap
from retime.errors import RetimeError
from retime.paths import MotionPath, TimingPath, motion_path
from retime.scene import Animation, Channel, Scene, Target
from retime.warp import TimeWarp

_EPS = 1e-7


@dataclass
class RetimeOptions:
    """Settings of one retiming.

    Attributes
    ----------
    method : str
        Correspondence method, one of :data:`retime.correspondence.METHODS` (default ``"auto"``).
    start : float or None
        New time of the first key, seconds (default: it keeps its time).
    fps : float or None
        Frame rate for ``snap``.
    snap : bool
        Put keys on frames of ``fps`` (order kept; a key that would land on
        its predecessor's frame goes to the next frame).
    feature_gap : float or None
        Minimum feature separation ``u``, pixels (default 3% of the path's
        size on screen).
    dwell_radius : float or None
        How still the pointer must be for a dwell, pixels (default 1.5% of
        the path's size, at least 3 px).
    dwell_min : float
        Shortest dwell, seconds of performance.
    min_key_gap : float
        Least time between successive keys, seconds (a frame when snapping).
    smoothing : float
        Gaussian width, samples, applied to the performance for arc length.
    samples : int
        Uniform motion-path samples (key times are added).
    pins : list of (float, float)
        User correspondences: (old animation time, performance time from its
        first sample), seconds.
    take3d : {"auto", "project", "match3d", "ignore"}
        How a take with depth (``perf_z``) is used (:mod:`retime.take3d`):
        flattened onto its plane into a sketch (``project``), matched
        against the world path in 3-D (``match3d``), or x, y only as a 2-D
        sketch in pixels (``ignore``); ``auto`` is ``match3d`` when (nearly)
        every sample has a finite z, else 2-D as without depth.
    """

    method: str = DEFAULT_METHOD
    start: float | None = None
    fps: float | None = None
    snap: bool = False
    feature_gap: float | None = None
    dwell_radius: float | None = None
    dwell_min: float = 0.15
    min_key_gap: float = 1e-3
    smoothing: float = 1.5
    samples: int = 4000
    pins: list[tuple[float, float]] = field(default_factory=list)
    take3d: str = "auto"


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


@dataclass
class KeyChange:
    """One key's move."""

    channel: str
    index: int
    old: float
    new: float
    follows: bool


@dataclass
class SpanInfo:
    """Where a partial retake (:func:`retime.partial.retime_span`) sits in the animation.

    Attributes
    ----------
    a, b : float
        The performed span, original animation time, seconds.
    overlap_before, overlap_after : float
        The blend on each side, seconds of original time (the requested
        overlap clipped to the animation's key range).
    i0 : int
        Index in the full motion path of the first sample of the sub-path
        that was performed: correspondence pair ``p`` is at full-path sample
        ``p.motion + i0``.
    i1 : int
        Index in the full motion path of its last sample.
    """

    a: float
    b: float
    overlap_before: float
    overlap_after: float
    i0: int
    i1: int

    @property
    def performed(self) -> tuple[float, float]:
        """(first, last) original time of the performed sub-path, seconds: the span and its overlaps."""
        return self.a - self.overlap_before, self.b + self.overlap_after


@dataclass
class RetimeResult:
    """Everything a retiming produced.

    ``span`` is None for a whole retiming; for a partial retake it says
    which part of ``motion`` the take, the correspondence and the anchors
    belong to (the correspondence indexes that sub-path).
    """

    scene: Scene
    animation: Animation
    channels: list[Channel]
    warp: TimeWarp
    motion: MotionPath
    timing: TimingPath
    correspondence: Correspondence
    anchors: list[Anchor]
    keys: list[KeyChange]
    deviation: dict
    notes: list[str]
    offset: float
    span: SpanInfo | None = None

    def report(self) -> dict:
        """A JSON-ready report: keys, correspondences, anchors, deviation, notes."""
        m, tp = self.motion, self.timing
        i0 = self.span.i0 if self.span is not None else 0
        out = {
            "method": self.correspondence.method,
            "view": self.motion.view.describe(),
            "keys": [
                {"channel": k.channel, "index": k.index, "old": k.old, "new": k.new, "follows": k.follows}
                for k in self.keys
            ],
            "correspondences": [
                {
                    "number": i,
                    "kind": int(p.kind),
                    "confidence": p.confidence,
                    "pinned": p.pinned,
                    "motion": {
                        "time": float(m.t[p.motion + i0]),
                        "arc": float(m.arc[p.motion + i0]),
                        "xy": m.screen[p.motion + i0].tolist(),
                    },
                    "timing": {
                        "time": float(tp.t[p.timing]),
                        "arc": float(tp.arc[p.timing]),
                        "xy": tp.screen[p.timing].tolist(),
                    },
                }
                for i, p in enumerate(self.correspondence.pairs)
            ],
            "anchors": [a.__dict__ for a in self.anchors],
            "warp": {"old": self.warp.old.tolist(), "new": self.warp.new.tolist()},
            "deviation": self.deviation,
            "performance": {"samples": int(tp.t.shape[0]), "duration": tp.duration, "time_offset": tp.t_offset},
            "notes": self.notes + self.correspondence.notes,
        }
        if self.span is not None:
            sp = self.span
            out["span"] = {"a": sp.a, "b": sp.b, "overlap_before": sp.overlap_before,
                           "overlap_after": sp.overlap_after, "motion_samples": [sp.i0, sp.i1]}
        return out


# --------------------------------------------------------------------------- fit
#: below this whole-match confidence (median over the path: 0.5 is a median distance of 5 % of the path's
#: size between the path and the aligned take) a retiming is reported as doubtful
LOW_CONFIDENCE = 0.5
#: the take's normalisation beyond these (scale factor either way, rotation in degrees) is doubtful
DOUBTFUL_SCALE = 2.0
DOUBTFUL_ROTATION = 45.0


def fit_warnings(result: "RetimeResult") -> list[str]:
    """What looks wrong with how a take fits its path, as sentences a user can act on (empty: nothing).

    A take drawn in another view, at another viewport size, or of another
    path shows as a low confidence (:data:`LOW_CONFIDENCE`), a large
    normalisation (:data:`DOUBTFUL_SCALE`, :data:`DOUBTFUL_ROTATION`), or
    many correspondences far from the path.  ``perftime retime`` refuses to
    write such a result unless told to (``--accept-low-confidence``).

    Parameters
    ----------
    result : RetimeResult

    Returns
    -------
    list of str
    """
    from retime.contour import Similarity

    corr = result.correspondence
    if result.timing.world is not None or corr.method == "match3d":
        return []  # 3-D takes report their own fit in the notes (retime.take3d)
    view = result.motion.view
    where = f"view {view.name!r}, viewport {view.width}x{view.height}"
    out = []
    if corr.confidence < LOW_CONFIDENCE:
        out.append(f"the take lies far from the path after alignment (confidence {corr.confidence:.2f}, below "
                   f"{LOW_CONFIDENCE}): was it drawn in this view and viewport ({where}) and of this target?")
    tr = corr.transform
    if isinstance(tr, Similarity):
        if not (1.0 / DOUBTFUL_SCALE <= tr.scale <= DOUBTFUL_SCALE):
            out.append(f"the take had to be scaled by {tr.scale:.2f} to fit the path: was it drawn at another "
                       f"viewport size or in another view ({where})?")
        rot = float(np.degrees(np.angle(np.exp(1j * tr.angle))))
        if abs(rot) > DOUBTFUL_ROTATION:
            out.append(f"the take had to be turned by {rot:+.0f} deg to fit the path: was it drawn in another view "
                       f"({where})?")
    inner = corr.pairs[1:-1]
    if len(inner) >= 4 and corr.confidence >= LOW_CONFIDENCE:
        far = sum(1 for p in inner if p.confidence < 0.3)
        mean = float(np.mean([p.confidence for p in inner]))
        if far > 0.25 * len(inner) or mean < LOW_CONFIDENCE + 0.1:
            out.append(f"{far} of {len(inner)} correspondences lie far from the path: part of the take follows "
                       "another course; check the picture (--plot)")
    return out


# --------------------------------------------------------------------------- target
def parse_target(scene: Scene, spec: str) -> Target:
    """``NODE`` or ``NODE@x,y,z`` (a point in the node's frame, scene units)."""
    name, _, off = spec.partition("@")
    node = scene.node_index(name)
    if not off:
        return Target(node)
    try:
        vals = [float(v) for v in off.split(",")]
    except ValueError:
        vals = []
    if len(vals) != 3 or not np.all(np.isfinite(vals)):
        raise RetimeError(f"--target {spec!r}: expected NODE or NODE@x,y,z with three numbers for the point")
    return Target(node, np.array(vals))


def choose_target(scene: Scene, animation: Animation) -> Target:
    """The moving node with the longest world path (leaves preferred on ties)."""
    animated = {c.node for c in animation.channels if c.path != "weights"}
    if not animated:
        raise RetimeError(f"animation {animation.name!r} animates no translation, rotation or scale")
    cands = [i for i in range(len(scene.nodes)) if animated & set(scene.ancestors(i)) and scene.nodes[i].camera is None]
    t = np.linspace(animation.start, animation.end, 400)
    best, best_len = None, -1.0
    for i in cands:
        p = scene.world_points(Target(i), t, animation)
        length = float(np.sum(np.linalg.norm(np.diff(p, axis=0), axis=1)))
        if length > best_len * (1 + 1e-9):
            best, best_len = i, length
    if best is None or best_len <= 0:
        raise RetimeError(
            "no node moves in this animation; pick a point off a rotating node's centre with --target NODE@x,y,z"
        )
    return Target(best)


# --------------------------------------------------------------------------- anchors
def _interp(x: np.ndarray | float, xp: np.ndarray, fp: np.ndarray) -> np.ndarray:
    return np.interp(np.atleast_1d(np.asarray(x, dtype=np.float64)), xp, fp)


def _insert(anchors: list[Anchor], a: Anchor, gap: float) -> bool:
    """Insert ``a`` keeping anchors ordered and apart in old and new time; False if it conflicts."""
    olds = [x.t0 for x in anchors]
    k = int(np.searchsorted(olds, a.t0))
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

    Parameters
    ----------
    q : ndarray, shape (m,)
        Old animation times, seconds, within the motion path's range.

    Returns
    -------
    ndarray, shape (m,)
        Seconds of performance time.
    """
    q = np.asarray(q, dtype=np.float64)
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
) -> list[Anchor]:
    """Point anchors at the keys, timed when the pen passed each key's point (:mod:`retime.follow`).

    Used for a 2-D take matched by a method that normalises the sketch onto
    the path (``auto``); the paper's methods keep their arc-length mapping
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

    Returns
    -------
    list of Anchor
        Kind ``"key"``, in order.
    """
    from retime.contour import Similarity
    from retime.follow import follow_keys

    tr = corr.transform
    if corr.method != "auto" or not isinstance(tr, Similarity) or timing.world is not None:
        return []
    t_m = motion.t
    n = t_m.shape[0]
    kt = np.asarray(knot_times, dtype=np.float64)
    idx = np.clip(np.searchsorted(t_m, kt), 0, n - 1)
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
    kts = follow_keys(motion, timing, tr(timing.smooth), idx, np.asarray(s_m, dtype=np.float64), s_t,
                      raw=raw, level=level)
    T0, T1 = float(timing.t[first]), float(timing.t[last])
    out = []
    for i, T, c in zip(idx, kts.T, kts.confidence):
        if c >= min_confidence and T0 < T < T1:
            out.append(Anchor(float(t_m[i]), float(t_m[i]), float(T), float(T), "key"))
    return out


def pen_frame(motion: MotionPath, timing: TimingPath, corr: Correspondence) -> tuple[np.ndarray | None, float]:
    """The take's raw positions on the motion path's screen and how much the pen shakes there.

    Returns
    -------
    X : ndarray, shape (n, 2), or None
        ``timing.screen`` under the correspondence's normalisation, pixels
        (None for a 3-D take).
    noise : float
        :func:`retime.follow.jitter_level` of ``X``, pixels (0 without ``X``).
    """
    from retime.contour import Similarity
    from retime.follow import jitter_level

    if timing.world is not None:
        return None, 0.0
    tr = corr.transform
    X = tr(timing.screen) if isinstance(tr, Similarity) else timing.screen
    return X, jitter_level(timing.t, X, max(motion.size, 1e-300))


def _edge(motion: MotionPath, timing: TimingPath, X: np.ndarray | None, noise: float, i: int, j_rest: int,
          j_move: int, arrive: bool, reach: float, by_speed: bool = False, strict: bool = False) -> float | None:
    """When the pen leaves (``arrive=False``) or reaches motion sample ``i``'s point, resting at ``j_rest``.

    ``by_speed``: read on the pen's speed (:func:`retime.follow.onset_by_speed`), else on its distance
    from the rest (:func:`retime.follow.rest_edge`).
    """
    from retime.follow import crossings, key_directions, onset_by_speed, rest_edge

    if X is None:
        return None
    r = np.array([max(min(0.01 * motion.size, reach), 1e-9)])
    t_in, t_out = key_directions(motion, np.array([i]), r)
    d = -t_in[0] if arrive else t_out[0]
    if not np.any(d):
        return None
    n = len(timing.t)
    j_rest, j_move = int(np.clip(j_rest, 0, n - 1)), int(np.clip(j_move, 0, n - 1))
    if arrive and j_move < j_rest:
        # a pen that runs on past the point before settling back reached it where it first crossed the
        # line through the point across the path (its rest is then no sign of when it arrived)
        g = (X[j_move : j_rest + 1] - motion.screen[i]) @ t_in[0]
        tt = timing.t[j_move : j_rest + 1]
        up = crossings(g, tt, 0.0, True)
        if up.size and float(g[tt >= up[0]].max()) > max(3.0 * noise, 0.003 * motion.size):
            return float(up[0])
    if by_speed:
        return onset_by_speed(timing.t, X, d, j_rest, j_move, reach, noise)
    e = rest_edge(timing.t, X, d, j_rest, j_move, reach, noise, strict=strict)
    # a hand that creeps while it rests shows no still stretch; its speed still shows the onset
    if e is not None or strict:  # (strict: an end, where a slow target traced exactly looks like a creeping pen)
        return e
    return onset_by_speed(timing.t, X, d, j_rest, j_move, reach, noise)


def _pairs_on_keys(motion: MotionPath, timing: TimingPath, corr: Correspondence, keys: list[Anchor]) -> None:
    """Move the correspondences that sit on keys to the take sample nearest each key's followed time.

    So the numbers a user sees on the take are where the keys' times come
    from (to within half a sample); pinned pairs and the ends stay.
    """
    at = {float(a.t0): a.T0 for a in keys}
    pairs = corr.pairs
    for k in range(1, len(pairs) - 1):
        p = pairs[k]
        T = at.get(float(motion.t[p.motion]))
        if T is None or p.pinned:
            continue
        j = int(np.clip(np.searchsorted(timing.t, T), 1, len(timing.t) - 1))
        j = j if abs(timing.t[j] - T) <= abs(timing.t[j - 1] - T) else j - 1
        if pairs[k - 1].timing < j < pairs[k + 1].timing:
            pairs[k] = replace(p, timing=j)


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

    ``keys`` are point anchors at key times (:func:`follow_anchors`);
    ``pen`` is :func:`pen_frame` of the take when the caller has it.
    """
    gap = opts.min_key_gap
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
    points = [
        Anchor(float(t_m[p.motion]), float(t_m[p.motion]), float(T_p[p.timing]), float(T_p[p.timing]),
               "pin" if p.pinned else "feature")
        for p in corr.pairs[1:-1]
    ]
    pins = [a for a in points if a.kind == "pin"]
    feats = [a for a in points if a.kind != "pin"]
    for t_old, t_new in opts.pins:
        pins.append(Anchor(float(t_old), float(t_old), float(t_new), float(t_new), "pin"))

    # provisional anchors (without holds) to know where each hold should fall in the performance
    prov = list(ends)
    for a in pins + feats:
        _insert(prov, a, gap)

    radius = opts.dwell_radius if opts.dwell_radius is not None else max(3.0, 0.015 * motion.size)
    motion_holds = motion.holds()
    X, noise = pen if pen is not None else pen_frame(motion, timing, corr)
    L_m = float(motion.arc[-1])

    def reach_to(i: int, j: int) -> float:
        return max(abs(float(motion.arc[j] - motion.arc[i])), 1e-3 * L_m)

    def refine(T_old: float, i: int, j_rest: int, j_move: int, arrive: bool, i_other: int) -> float:
        e = _edge(motion, timing, X, noise, i, j_rest, j_move, arrive, reach_to(i, i_other))
        return T_old if e is None else e

    def neighbour_T(t_old: float, before: bool) -> float | None:
        # the performance time of the nearest provisional anchor before (after) old time t_old
        cands = [a.T1 for a in prov if a.t1 < t_old] if before else [a.T0 for a in prov if a.t0 > t_old]
        if not cands:
            return None
        return max(cands) if before else min(cands)
    dwells = timing.dwells(radius, opts.dwell_min) if motion_holds else []
    holds = []
    for i0, i1 in motion_holds:
        ta, tb = float(t_m[i0]), float(t_m[i1])
        if tb - ta <= 0:
            continue
        Tex = float(desired_times(np.array([ta]), prov, motion, timing)[0])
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
            Tb, Ta = neighbour_T(ta, True), neighbour_T(tb, False)
            jb_move = int(np.searchsorted(T_p, Tb)) if Tb is not None else max(j0 - span_j, 0)
            ja_move = int(np.searchsorted(T_p, Ta)) if Ta is not None else min(j1 + span_j, len(T_p) - 1)
            T_leave = refine(float(T_p[j1]), i1, jm, ja_move, False, i_next)
            T_arrive = refine(float(T_p[j0]), i0, jm, jb_move, True, i_prev)
            if not T_arrive < T_leave:
                T_arrive, T_leave = float(T_p[j0]), float(T_p[j1])
            best = (best[0], j0, j1, T_arrive, T_leave)
        if i0 == 0:
            # a hold at the very start lasts until the performer first leaves the start
            if best is not None and best[1] <= first.timing + 1:
                holds.append(Anchor(ta, tb, ends[0].T0, max(best[4], ends[0].T0 + gap), "hold", "dwell at start"))
            else:
                holds.append(Anchor(ta, tb, ends[0].T0, ends[0].T0 + gap, "hold", "no dwell at start"))
                notes.append(f"hold {ta:.3f}-{tb:.3f} s at the start: the performance does not wait there; it now lasts {gap:.3f} s")
            continue
        if i1 == len(t_m) - 1:
            if best is not None and best[2] >= last.timing - 1:
                holds.append(Anchor(ta, tb, min(best[3], ends[1].T0 - gap), ends[1].T0, "hold", "dwell at end"))
                continue
            # a hand that creeps while it rests stays within no radius: when it came to rest, from its motion
            Tb = neighbour_T(ta, True)
            j_move = int(np.searchsorted(T_p, Tb)) if Tb is not None else (first.timing + last.timing) // 2
            e = _edge(motion, timing, X, noise, i0, last.timing, j_move, True, reach_to(i0, i_prev))
            if e is not None and (Tb is None or e > Tb + gap) and e < ends[1].T0 - gap:
                holds.append(Anchor(ta, tb, e, ends[1].T0, "hold", "rest at end"))
            else:
                holds.append(Anchor(ta, tb, ends[1].T0 - gap, ends[1].T0, "hold", "no dwell at end"))
                notes.append(f"hold {ta:.3f}-{tb:.3f} s at the end: the performance does not wait there; it now lasts {gap:.3f} s")
            continue
        if best is not None:
            holds.append(Anchor(ta, tb, best[3], best[4], "hold", "dwell"))
        else:
            holds.append(Anchor(ta, tb, Tex - gap / 2, Tex + gap / 2, "hold", "no dwell"))
            notes.append(
                f"hold {ta:.3f}-{tb:.3f} s: the performer did not pause there; it now lasts {gap:.3f} s "
                "(pause the pointer where the object should wait)"
            )

    if corr.method == "auto" and X is not None:
        # the ends where the pen leaves the start and comes to rest at the end (a reaction lag and the rest
        # after the stroke are not part of the timing)
        n_m = len(t_m)
        inner_T = sorted(a.T0 for a in (keys or []) + feats)
        inner_t = sorted(a.t0 for a in (keys or []) + feats)
        j_first, j_last = first.timing, last.timing
        # the pen resting at an end of the path before (after) the matched part: an onset there is the end
        tol_end = max(0.02 * motion.size, 4.0 * noise)
        n_t = len(T_p)
        # (the part of the take cut off before the match is a rest, not overshoot, when the pen hardly moves)
        rest0 = 0 if float(np.ptp(X[: j_first + 1], axis=0).max()) <= tol_end else j_first
        rest1 = n_t - 1 if float(np.ptp(X[j_last:], axis=0).max()) <= tol_end else j_last
        j_a = int(np.searchsorted(T_p, inner_T[0])) if inner_T else j_first + (j_last - j_first) // 4
        i_a = int(np.searchsorted(t_m, inner_t[0])) if inner_t else n_m // 4
        j_b = int(np.searchsorted(T_p, inner_T[-1])) if inner_T else j_last - (j_last - j_first) // 4
        i_b = int(np.searchsorted(t_m, inner_t[-1])) if inner_t else 3 * n_m // 4
        if not any(h.t0 == t_m[0] for h in holds):
            e = _edge(motion, timing, X, noise, 0, rest0, j_a, False, reach_to(0, i_a), by_speed=True)
            if e is not None and e < (inner_T[0] if inner_T else ends[1].T0) - gap:
                ends[0] = Anchor(ends[0].t0, ends[0].t1, e, e, "start", "where the pen leaves the start")
        if not any(h.t1 == t_m[-1] for h in holds):
            e = _edge(motion, timing, X, noise, n_m - 1, rest1, j_b, True, reach_to(n_m - 1, i_b), strict=True)
            if e is not None and e > (inner_T[-1] if inner_T else ends[0].T0) + gap:
                ends[1] = Anchor(ends[1].t0, ends[1].t1, e, e, "end", "where the pen comes to rest at the end")

    anchors: list[Anchor] = []
    # ends first; a hold touching an end replaces that end
    start_hold = next((h for h in holds if h.t0 == ends[0].t0), None)
    end_hold = next((h for h in holds if h.t1 == ends[1].t1), None)
    anchors.append(start_hold or ends[0])
    anchors.append(end_hold or ends[1])
    if anchors[0].T1 + gap > anchors[1].T0:
        raise RetimeError("the performance is too short for the holds at its ends")
    # pins before holds: a hold whose pause lands on the wrong side of a pin gives way to the pin
    for a in pins:
        if not _insert(anchors, a, gap):
            raise RetimeError(
                f"pin {a.t0:.3f} s -> {a.T0:.3f} s crosses another pin or a hold at an end; pins must keep the order"
            )
    for h in holds:
        if h is start_hold or h is end_hold:
            continue
        if not _insert(anchors, h, gap):
            notes.append(f"hold {h.t0:.3f}-{h.t1:.3f} s could not be placed in order; it follows the arc mapping")
    for a in keys or []:
        _insert(anchors, a, gap)
    dropped = 0
    for a in feats:
        if not _insert(anchors, a, gap):
            dropped += 1
    if dropped:
        notes.append(f"{dropped} correspondence(s) dropped: they fell inside a hold or out of order")
    return anchors


# --------------------------------------------------------------------------- main
def _knot_mask(times: np.ndarray, driving: list[Channel]) -> np.ndarray:
    """Which candidate times may be warp knots: not strictly inside a moving segment of a driving channel."""
    ok = np.ones(times.shape, dtype=bool)
    span = max(times[-1] - times[0], 1e-300)
    tol = 1e-9 * span
    for ch in driving:
        c = ch.curve
        if c.n_keys < 2:
            continue
        act = c.active_segments()
        a = c.times[:-1][act]
        b = c.times[1:][act]
        if a.size == 0:
            continue
        k = np.searchsorted(a, times, side="right") - 1
        valid = k >= 0
        kk = np.clip(k, 0, a.size - 1)
        inside = valid & (times > a[kk] + tol) & (times < b[kk] - tol)
        ok &= ~inside
    return ok


def _strictly_increasing(x: np.ndarray, gap: float) -> np.ndarray:
    y = x.copy()
    for i in range(1, y.shape[0]):
        if y[i] < y[i - 1] + gap:
            y[i] = y[i - 1] + gap
    return y


def _effective_gap(opts: RetimeOptions) -> float:
    """Least time between successive keys, seconds: ``opts.min_key_gap``, at least a frame when snapping."""
    gap = opts.min_key_gap
    if opts.snap:
        if not opts.fps or opts.fps <= 0:
            raise RetimeError("--snap needs --fps N (a positive frame rate)")
        gap = max(gap, 1.0 / opts.fps)
    return gap


def _check_target(scene: Scene, animation: Animation, target: Target) -> tuple[list[Channel], list[Channel], str]:
    """The channels of ``target`` and those that drive it; raise if there is no timing to change."""
    chans = scene.target_channels(target, animation)
    driving = scene.driving_channels(target, animation)
    tname = scene.nodes[target.node].name
    if not driving:
        raise RetimeError(
            f"target {tname!r} is not animated in {animation.name!r}: no channel of it or its parents moves it"
            + ("; its own rotation/scale do not move its origin: try --target NODE@x,y,z" if chans else "")
        )
    few = [c for c in driving if c.curve.n_keys < 2]
    if len(few) == len(driving):
        raise RetimeError(f"target {tname!r} has fewer than two keys; there is no timing to change")
    return chans, driving, tname


def _check_moves(motion: MotionPath, tname: str) -> None:
    if not motion.arc[-1] > 1e-9 * max(motion.size, 1.0) or motion.size <= 0:
        raise RetimeError(
            f"target {tname!r} does not move in view {motion.view.name!r}; choose another view or target"
        )


def _match(
    motion: MotionPath,
    perf_t: np.ndarray,
    perf_xy: np.ndarray,
    perf_z: np.ndarray | None,
    opts: RetimeOptions,
    o: RetimeOptions,
    correspondence: Correspondence | None,
    performance_name: str,
    notes: list[str],
    knot_times: np.ndarray | None = None,
) -> tuple[TimingPath, MotionPath, Correspondence, list[Anchor]]:
    """Timing path, the motion path anchors follow, correspondence and anchors of a take of ``motion``."""
    from retime import take3d as _t3

    mode3 = _t3.resolve_mode(opts.take3d, perf_z)
    anchor_motion = motion
    if mode3 == "ignore":
        timing = TimingPath.from_arrays(perf_t, perf_xy, opts.smoothing, performance_name)
        if perf_z is not None and _t3.depth_fraction(perf_z) > 0:
            notes.append("take3d: ignore — the take's depth left out; x, y used as a sketch in pixels")
    else:
        xyz = np.column_stack([np.asarray(perf_xy, dtype=np.float64).reshape(-1, 2),
                               np.asarray(perf_z, dtype=np.float64).reshape(-1)])
        timing, _proj, tnotes = _t3.timing_path_3d(perf_t, xyz, motion, mode3, opts.smoothing, performance_name)
        notes.extend(tnotes)
        if mode3 == "match3d":
            # anchors follow the path in space on both sides (the take's arc is its 3-D arc)
            anchor_motion = _t3.with_world_arc(motion)
    u = opts.feature_gap if opts.feature_gap is not None else feature_gap(motion)
    if correspondence is None and mode3 == "match3d":
        corr = _t3.match3d_correspondence(anchor_motion, timing)
        if opts.method != DEFAULT_METHOD:
            notes.append(f"take3d: method {opts.method!r} is for 2-D sketches; the 3-D take was matched by match3d "
                         "(--take3d project uses the method)")
    else:
        corr = correspondence or correspond(opts.method, motion, timing, u)
    corr.validate(len(motion.t), len(timing.t))
    pen = pen_frame(anchor_motion, timing, corr)  # once, for the keys and for the holds and ends
    keys = follow_anchors(anchor_motion, timing, corr, knot_times, pen=pen) if knot_times is not None else None
    if keys:
        _pairs_on_keys(anchor_motion, timing, corr, keys)
    anchors = build_anchors(anchor_motion, timing, corr, o, notes, keys, pen)
    return timing, anchor_motion, corr, anchors


def _snap_knots(new_knots: np.ndarray, opts: RetimeOptions) -> np.ndarray:
    """Knot times put on frames of ``opts.fps`` when snapping (order kept), else as they are."""
    if opts.snap:
        fr = np.round(new_knots * opts.fps) / opts.fps
        return _strictly_increasing(fr, 1.0 / opts.fps)
    return new_knots


def warp_knots(scene: Scene, animation: Animation, target: Target) -> tuple[np.ndarray, np.ndarray]:
    """The key times of ``target``'s channels and which of them may be knots of a warp.

    A key time strictly inside a moving segment of another driving channel
    is not a knot: it must follow its neighbours linearly so the channels
    stay in step (see the module's docstring).

    Returns
    -------
    key_times : ndarray, shape (k,)
        Every key time of the channels of ``target`` (its own and its
        parents'), seconds, sorted, unique.
    knot_ok : ndarray of bool, shape (k,)
        True where the key time is a free knot; ``key_times[knot_ok]`` are
        the knots of every warp :func:`retime_animation` builds.
    """
    chans = scene.target_channels(target, animation)
    driving = scene.driving_channels(target, animation)
    if not chans:
        raise RetimeError("the target has no animated channels")
    key_times = np.unique(np.concatenate([c.curve.times for c in chans]))
    return key_times, _knot_mask(key_times, driving)


@dataclass
class AppliedWarp:
    """The original channels moved in time by a warp (:func:`apply_warp`).

    Attributes
    ----------
    scene : Scene
        A copy of the scene with the retimed animation in place of the old one.
    animation : Animation
        The retimed animation (channels that do not drive the target unchanged).
    channels : list of Channel
        The retimed channels of the target, in :meth:`Scene.target_channels` order.
    keys : list of KeyChange
        Every key's old and new time.
    deviation : dict
        Measured spatial deviation (see :class:`RetimeResult`).
    notes : list of str
        Tangents fixed or broken, keys that follow their neighbours.
    """

    scene: Scene
    animation: Animation
    channels: list[Channel]
    keys: list[KeyChange]
    deviation: dict
    notes: list[str]


def apply_warp(
    scene: Scene,
    animation: Animation,
    target: Target,
    warp: TimeWarp,
    opts: RetimeOptions | None = None,
    *,
    motion: MotionPath,
    measure: bool = True,
) -> AppliedWarp:
    """Move every key of the channels that drive ``target`` to its warped time, keeping the path.

    Each key goes to ``warp(old time)`` (put on frames with ``opts.snap``,
    and kept strictly increasing, at least ``opts.min_key_gap`` apart
    where the warp would bring keys together); handle time offsets are
    scaled per segment (auto tangents frozen, handles broken where the
    speed differs on each side) so each curve's path is unchanged.

    Parameters
    ----------
    scene, animation, target
        What to retime; never modified.
    warp : TimeWarp
        Old animation time to new time, seconds.  Its knots inside the key
        range must be free knots (:func:`warp_knots`), as every warp
        retiming builds: a knot inside another driving channel's moving
        segment would put the channels out of step.
    opts : RetimeOptions
        ``snap``, ``fps`` and ``min_key_gap`` are used.
    motion : MotionPath
        The target's motion path (of the original animation), for the
        measured deviation.
    measure : bool
        Measure the spatial deviation (one more evaluation of the path).

    Returns
    -------
    AppliedWarp

    Raises
    ------
    RetimeError
        ``warp`` has a knot where no knot may be; ``--snap`` without ``--fps``.
    """
    opts = opts or RetimeOptions()
    gap = _effective_gap(opts)
    key_times, knot_ok = warp_knots(scene, animation, target)
    knots = key_times[knot_ok]
    inner = warp.old[(warp.old > key_times[0]) & (warp.old < key_times[-1])]
    if inner.size:
        tol = 1e-9 * max(float(key_times[-1] - key_times[0]), 1e-300)
        k = np.searchsorted(knots, inner)
        hi = np.minimum(k, knots.shape[0] - 1)
        lo = np.maximum(k - 1, 0)
        near = np.minimum(np.abs(knots[hi] - inner), np.abs(knots[lo] - inner))
        bad = inner[near > tol]
        if bad.size:
            raise RetimeError(
                f"apply_warp: warp has knot(s) at {', '.join(f'{b:.6g}' for b in bad[:5])} s, which are not free key "
                "times of the target's channels; build warps on warp_knots(...) so the path stays the same"
            )
    notes: list[str] = []
    chans = scene.target_channels(target, animation)
    new_channels: list[Channel] = []
    keys: list[KeyChange] = []
    by_id = {}
    for ch in chans:
        nt = warp(ch.curve.times)
        if opts.snap:
            nt = np.round(nt * opts.fps) / opts.fps
            nt = _strictly_increasing(nt, 1.0 / opts.fps)
        elif ch.curve.n_keys > 1 and not np.all(np.diff(nt) > 0):
            nt = _strictly_increasing(nt, gap)
        curve, cnotes = ch.curve.retimed(nt)
        if cnotes["frozen_auto"]:
            notes.append(f"{ch.label(scene)}: {len(cnotes['frozen_auto'])} auto tangent(s) fixed so the path stays put")
        if cnotes["broken"]:
            notes.append(f"{ch.label(scene)}: handles of key(s) {cnotes['broken']} broken (speed differs on each side)")
        new_ch = replace(ch, curve=curve)
        new_channels.append(new_ch)
        by_id[id(ch)] = new_ch
        follows = ~np.isin(ch.curve.times, knots)
        for i in range(ch.curve.n_keys):
            keys.append(KeyChange(ch.label(scene), i, float(ch.curve.times[i]), float(nt[i]), bool(follows[i])))
    new_anim = Animation(animation.name, [by_id.get(id(c), c) for c in animation.channels])
    new_scene = replace(
        scene, animations=[new_anim if a is animation else a for a in scene.animations], meta=dict(scene.meta)
    )

    # measured spatial deviation: the new animation at W(t) against the old one at t
    size = motion.world_size
    deviation: dict = {"measured": measure, "path_size_world": size, "samples": int(motion.t.shape[0])}
    if measure:
        new_world = new_scene.world_points(target, warp(motion.t), new_anim)
        dev_world = np.linalg.norm(new_world - motion.world, axis=1)
        dev_px = np.linalg.norm(motion.view.project(new_world) - motion.screen, axis=1)
        deviation.update(
            max_world=float(dev_world.max()),
            max_pixels=float(dev_px.max()),
            relative=float(dev_world.max() / size) if size > 0 else 0.0,
            meaning="largest distance between the old path at t and the new path at warp(t); "
            "bounds the Hausdorff distance between the two paths",
        )
    if np.sum(~knot_ok):
        notes.append(
            f"{int(np.sum(~knot_ok))} key time(s) lie inside another driving channel's moving segment; "
            "they follow their neighbours so the channels stay in step"
        )
    return AppliedWarp(new_scene, new_anim, new_channels, keys, deviation, notes)


def retime_animation(
    scene: Scene,
    animation: Animation,
    target: Target,
    view_factory: Callable[[np.ndarray], View],
    perf_t: np.ndarray,
    perf_xy: np.ndarray,
    opts: RetimeOptions | None = None,
    *,
    perf_z: np.ndarray | None = None,
    performance_name: str = "performance",
    correspondence: Correspondence | None = None,
    motion: MotionPath | None = None,
    measure: bool = True,
) -> RetimeResult:
    """Retime the channels that drive ``target`` to a performance.

    Parameters
    ----------
    scene, animation, target
        What to retime.
    view_factory : callable
        ``world path (m, 3) -> View`` the performance was drawn in.
    perf_t : ndarray, shape (n,)
        Performance sample times, seconds (any origin; already scaled back
        for a slowed-down playback).
    perf_xy : ndarray, shape (n, 2)
        Pointer positions, viewport pixels (for a 3-D take: its x, y in the
        device's frame, metres).
    opts : RetimeOptions
    perf_z : ndarray, shape (n,), optional
        Depth of a 3-D take (x, y, z in metres in the camera frame, OpenCV
        convention: x right, y down, z forward), NaN where a sample has
        none; used as ``opts.take3d`` says.  The mode used is recorded in
        the result's notes.
    correspondence : Correspondence, optional
        Use this instead of computing one (e.g. edited by hand).
    motion : MotionPath, optional
        A motion path sampled before for the same scene, animation, target
        and view (an interactive front end re-matches a growing take
        against one path).
    measure : bool
        Measure the spatial deviation of the result (costs one more
        evaluation of the path).

    Returns
    -------
    RetimeResult
    """
    opts = opts or RetimeOptions()
    notes: list[str] = []
    chans, driving, tname = _check_target(scene, animation, target)
    gap = _effective_gap(opts)
    o = replace(opts, min_key_gap=gap)

    if motion is None:
        motion = motion_path(scene, animation, target, view_factory, opts.samples)
    _check_moves(motion, tname)
    key_times = np.unique(np.concatenate([c.curve.times for c in chans]))
    knot_ok = _knot_mask(key_times, driving)
    knots = key_times[knot_ok]
    timing, anchor_motion, corr, anchors = _match(
        motion, perf_t, perf_xy, perf_z, opts, o, correspondence, performance_name, notes, knots
    )

    new_knots = desired_times(knots, anchors, anchor_motion, timing)
    new_knots = _strictly_increasing(new_knots, gap)
    first_old = float(key_times[0])
    start = first_old if opts.start is None else float(opts.start)
    offset = start - float(new_knots[0])
    new_knots = _snap_knots(new_knots + offset, opts)
    if knots.shape[0] < 2:
        raise RetimeError("only one key time can move freely; nothing to retime")
    warp = TimeWarp(knots, new_knots)

    applied = apply_warp(scene, animation, target, warp, opts, motion=motion, measure=measure)
    notes.extend(applied.notes)
    return RetimeResult(
        applied.scene, applied.animation, applied.channels, warp, motion, timing, corr, anchors, applied.keys,
        applied.deviation, notes, offset
    )
