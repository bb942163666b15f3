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

from dataclasses import dataclass, replace
from typing import Callable, Iterable

import numpy as np

from retime.anchors import Anchor, build_anchors, desired_times, follow_anchors, pairs_on_keys, pen_frame
from retime.camera import View
from retime.contour import row_norms
from retime.correspondence import DEFAULT_METHOD, Correspondence, correspond, feature_gap
from retime.errors import RetimeError
from retime.options import RetimeOptions
from retime.paths import MotionPath, TimingPath, motion_path
from retime.performance import Performance, timing_path
from retime.scene import Animation, Channel, Scene, Target, parse_target_spec
from retime.take3d import match3d_correspondence
from retime.warp import TimeRange, TimeWarp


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
    def performed(self) -> TimeRange:
        """(first, last) original time of the performed sub-path, seconds: the span and its overlaps."""
        return TimeRange(self.a - self.overlap_before, self.b + self.overlap_after)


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
def parse_target(scene: Scene, spec: str, follow: Iterable[str] = ()) -> Target:
    """``NODE``, ``NODE@x,y,z``, ``NODE:weights`` or a pointer, with ``--with`` channels (:func:`retime.scene.parse_target_spec`)."""
    return parse_target_spec(scene, spec, follow)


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


# --------------------------------------------------------------------------- main
def knot_mask(times: np.ndarray, driving: list[Channel]) -> np.ndarray:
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
        kk = np.maximum(np.minimum(k, a.size - 1), 0)
        inside = valid & (times > a[kk] + tol) & (times < b[kk] - tol)
        ok &= ~inside
    return ok


def strictly_increasing(x: np.ndarray, gap: float) -> np.ndarray:
    """``x`` (shape (m,), seconds) with each value raised to at least ``gap`` after its predecessor."""
    y = np.array(x, dtype=np.float64)
    if y.shape[0] < 2 or np.all(y[1:] >= y[:-1] + gap):
        return y  # nothing to raise (the loop below would leave every value)
    v = y.tolist()  # the same double arithmetic on Python floats, without numpy's per-element cost
    for i in range(1, len(v)):
        if v[i] < v[i - 1] + gap:
            v[i] = v[i - 1] + gap
    return np.array(v, dtype=np.float64)


def effective_gap(opts: RetimeOptions) -> float:
    """Least time between successive keys, seconds: ``opts.min_key_gap``, at least a frame when snapping."""
    gap = opts.min_key_gap
    if opts.snap:
        if not opts.fps or opts.fps <= 0:
            raise RetimeError("--snap needs --fps N (a positive frame rate)")
        gap = max(gap, 1.0 / opts.fps)
    return gap


def check_target(scene: Scene, animation: Animation, target: Target) -> tuple[list[Channel], list[Channel], str]:
    """The channels of ``target`` and those that drive it; raise if there is no timing to change."""
    chans = scene.target_channels(target, animation)
    driving = scene.driving_channels(target, animation)
    tname = target.label(scene)
    if not driving:
        raise RetimeError(
            f"target {tname!r} is not animated in {animation.name!r}: no channel of it or its parents moves it"
            + ("; its own rotation/scale do not move its origin: try --target NODE@x,y,z" if chans else "")
        )
    few = [c for c in driving if c.curve.n_keys < 2]
    if len(few) == len(driving):
        raise RetimeError(f"target {tname!r} has fewer than two keys; there is no timing to change")
    return chans, driving, tname


def check_moves(motion: MotionPath, tname: str) -> None:
    """Raise :class:`RetimeError` when target ``tname``'s path has no length on screen."""
    if not motion.arc[-1] > 1e-9 * max(motion.size, 1.0) or motion.size <= 0:
        raise RetimeError(
            f"target {tname!r} does not move in view {motion.view.name!r}; choose another view or target"
        )


def match_take(
    motion: MotionPath,
    performance: Performance,
    opts: RetimeOptions,
    o: RetimeOptions,
    correspondence: Correspondence | None,
    notes: list[str],
    knot_times: np.ndarray | None = None,
) -> tuple[TimingPath, MotionPath, Correspondence, list[Anchor]]:
    """Timing path, the motion path anchors follow, correspondence and anchors of a take of ``motion``.

    Parameters
    ----------
    motion : MotionPath
        The path (or sub-path) the take performs.
    performance : Performance
        The take; :func:`retime.performance.timing_path` makes its timing path.
    opts : RetimeOptions
        As given; ``o`` is ``opts`` with the effective least key gap (:func:`effective_gap`).
    correspondence : Correspondence or None
        Use this one (e.g. edited by hand) instead of matching with ``opts.method``.
    notes : list of str
        Appended to.
    knot_times : ndarray, shape (k,), optional
        Free knots of the warp, seconds, for keys followed on the pen.
    """
    take = timing_path(performance, motion, opts.take3d, opts.smoothing)
    notes.extend(take.notes)
    timing, anchor_motion = take.timing, take.motion
    u = opts.feature_gap if opts.feature_gap is not None else feature_gap(motion)
    if correspondence is None and take.mode == "match3d":
        corr = match3d_correspondence(anchor_motion, timing)
        if opts.method != DEFAULT_METHOD:
            notes.append(f"take3d: method {opts.method!r} is for 2-D sketches; the 3-D take was matched by match3d "
                         "(--take3d project uses the method)")
    else:
        corr = correspondence or correspond(opts.method, motion, timing, u)
    corr.validate(len(motion.t), len(timing.t))
    pen = pen_frame(anchor_motion, timing, corr)  # once, for the keys and for the holds and ends
    keys = None if knot_times is None else follow_anchors(anchor_motion, timing, corr, knot_times, pen=pen, notes=notes)
    if keys:
        pairs_on_keys(anchor_motion, timing, corr, keys)
    anchors = build_anchors(anchor_motion, timing, corr, o, notes, keys, pen)
    return timing, anchor_motion, corr, anchors


def snap_knots(new_knots: np.ndarray, opts: RetimeOptions) -> np.ndarray:
    """Knot times put on frames of ``opts.fps`` when snapping (order kept), else as they are."""
    if opts.snap:
        fr = np.round(new_knots * opts.fps) / opts.fps
        return strictly_increasing(fr, 1.0 / opts.fps)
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
    return key_times, knot_mask(key_times, driving)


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


def _is_knot(times: np.ndarray, knots: np.ndarray) -> np.ndarray:
    """``np.isin(times, knots)`` for sorted distinct ``knots`` (a search per time instead of numpy's sort)."""
    if knots.shape[0] == 0:
        return np.zeros(times.shape, dtype=bool)
    k = np.minimum(np.searchsorted(knots, times), knots.shape[0] - 1)
    return knots[k] == times


def _check_free_knots(warp: TimeWarp, key_times: np.ndarray, knots: np.ndarray) -> None:
    """Raise unless every knot of ``warp`` inside the key range is a free key time (``knots``, seconds)."""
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


def path_deviation(new_scene: Scene, new_anim: Animation, target: Target, warp: TimeWarp, motion: MotionPath,
                   measure: bool = True) -> dict:
    """The measured spatial deviation: the new animation at ``warp(t)`` against the old path at ``t``.

    Parameters
    ----------
    new_scene, new_anim
        The retimed scene and animation.
    target : Target
    warp : TimeWarp
        Old time to new time, seconds.
    motion : MotionPath
        The old path (its samples, world points and screen points).
    measure : bool
        False: only the path's size and sample count (no evaluation).

    Returns
    -------
    dict
        ``measured``, ``path_size_world``, ``samples``; when measured also ``max_world`` (scene units),
        ``max_pixels``, ``relative`` (of the path's size) and ``meaning``.
    """
    size = motion.world_size
    deviation: dict = {"measured": measure, "path_size_world": size, "samples": int(motion.t.shape[0])}
    if measure:
        new_world = new_scene.world_points(target, warp(motion.t), new_anim)
        dev_world = row_norms(new_world - motion.world)
        dev_px = row_norms(motion.view.project(new_world) - motion.screen)
        deviation.update(
            max_world=float(dev_world.max()),
            max_pixels=float(dev_px.max()),
            relative=float(dev_world.max() / size) if size > 0 else 0.0,
            meaning="largest distance between the old path at t and the new path at warp(t); "
            "bounds the Hausdorff distance between the two paths",
        )
    return deviation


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
    key_times, knot_ok = warp_knots(scene, animation, target)
    return _apply_warp(scene, animation, target, warp, opts, motion, measure,
                       scene.target_channels(target, animation), key_times, knot_ok)


def _apply_warp(scene: Scene, animation: Animation, target: Target, warp: TimeWarp, opts: RetimeOptions | None,
                motion: MotionPath, measure: bool, chans: list[Channel], key_times: np.ndarray,
                knot_ok: np.ndarray) -> AppliedWarp:
    """:func:`apply_warp` given the target's channels and :func:`warp_knots` (when the caller has them)."""
    opts = opts or RetimeOptions()
    gap = effective_gap(opts)
    knots = key_times[knot_ok]
    _check_free_knots(warp, key_times, knots)
    notes: list[str] = []
    new_channels: list[Channel] = []
    keys: list[KeyChange] = []
    by_id = {}
    for ch in chans:
        nt = warp(ch.curve.times)
        if opts.snap:
            nt = np.round(nt * opts.fps) / opts.fps
            nt = strictly_increasing(nt, 1.0 / opts.fps)
        elif ch.curve.n_keys > 1 and not np.all(np.diff(nt) > 0):
            nt = strictly_increasing(nt, gap)
        curve, cnotes = ch.curve.retimed(nt)
        if cnotes["frozen_auto"]:
            notes.append(f"{ch.label(scene)}: {len(cnotes['frozen_auto'])} auto tangent(s) fixed so the path stays put")
        if cnotes["broken"]:
            notes.append(f"{ch.label(scene)}: handles of key(s) {cnotes['broken']} broken (speed differs on each side)")
        new_ch = replace(ch, curve=curve)
        new_channels.append(new_ch)
        by_id[id(ch)] = new_ch
        follows = (~_is_knot(ch.curve.times, knots)).tolist()
        label = ch.label(scene)
        keys.extend(KeyChange(label, i, old, new, f)
                    for i, (old, new, f) in enumerate(zip(ch.curve.times.tolist(), nt.tolist(), follows)))
    new_anim = Animation(animation.name, [by_id.get(id(c), c) for c in animation.channels])
    new_scene = replace(
        scene, animations=[new_anim if a is animation else a for a in scene.animations], meta=dict(scene.meta)
    )

    deviation = path_deviation(new_scene, new_anim, target, warp, motion, measure)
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
    performance: Performance,
    opts: RetimeOptions | None = None,
    *,
    view_factory: Callable[[np.ndarray], View] | None = None,
    correspondence: Correspondence | None = None,
    motion: MotionPath | None = None,
    measure: bool = True,
) -> RetimeResult:
    """Retime the channels that drive ``target`` to a performance.

    Parameters
    ----------
    scene, animation, target
        What to retime.
    performance : Performance
        The take (:class:`retime.performance.Performance`): times in seconds
        (any origin, already scaled back for a slowed-down playback),
        positions in viewport pixels, or x, y, z in metres for a 3-D take
        (used as ``opts.take3d`` says; the mode used is recorded in the
        result's notes).
    opts : RetimeOptions
    view_factory : callable, optional
        ``world path (m, 3) -> View`` the performance was drawn in; default
        :meth:`Performance.view_factory` (its own view and viewport, else the
        front view at 1280 x 720).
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
    chans, driving, tname = check_target(scene, animation, target)
    gap = effective_gap(opts)
    o = replace(opts, min_key_gap=gap)

    if motion is None:
        vf = view_factory or performance.view_factory(scene, animation)
        motion = motion_path(scene, animation, target, vf, opts.samples)
    check_moves(motion, tname)
    key_times = np.unique(np.concatenate([c.curve.times for c in chans]))
    knot_ok = knot_mask(key_times, driving)
    knots = key_times[knot_ok]
    timing, anchor_motion, corr, anchors = match_take(motion, performance, opts, o, correspondence, notes, knots)

    new_knots = desired_times(knots, anchors, anchor_motion, timing)
    new_knots = strictly_increasing(new_knots, gap)
    first_old = float(key_times[0])
    start = first_old if opts.start is None else float(opts.start)
    offset = start - float(new_knots[0])
    new_knots = snap_knots(new_knots + offset, opts)
    if knots.shape[0] < 2:
        raise RetimeError("only one key time can move freely; nothing to retime")
    warp = TimeWarp(knots, new_knots)

    applied = _apply_warp(scene, animation, target, warp, opts, motion, measure, chans, key_times, knot_ok)
    notes.extend(applied.notes)
    return RetimeResult(
        applied.scene, applied.animation, applied.channels, warp, motion, timing, corr, anchors, applied.keys,
        applied.deviation, notes, offset
    )
