"""The studio's state, without a window: scene, view, takes, the match, undo and redo.

Everything the studio window does goes through a :class:`Session`, so the
tests can drive it directly and the window is only input and drawing.

Times
-----
*Original time* is the scene's own animation time (seconds); the motion
path is sampled in it and never changes.  The current timing is a
:class:`retime.warp.TimeWarp` from original time to new time.  A take's
*performance time* is seconds from its first sample, already scaled back
by the playback speed the performer watched (a take performed while the
animation played at 0.5x runs twice as long as the timing it means).

Coordinates
-----------
Positions are *viewport pixels* of the session's logical viewport
(``viewport``, default 1280 x 720; origin top-left, y down): the motion
path is projected into it, 2-D takes are stored in it, and the window
scales it to its own size.  A 3-D take keeps its metres (x, y, z in the
device's camera frame) and is flattened onto its best plane for matching
(``take3d=project``), so it can be edited like a sketch.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np

from capture.samples import performance_span
from retime.camera import PRESETS, VALUES, make_view, view_spec_for
from retime.correspondence import DEFAULT_METHOD, METHODS, Correspondence, correspond, feature_gap, sub_motion
from retime.editing import CorrespondenceEditor
from retime.errors import RetimeError
from retime.paths import MotionPath, TimingPath, motion_path
from retime.performance import Performance, PerformedAgainst, timing_path
from retime.retime import RetimeOptions, RetimeResult, choose_target, parse_target, retime_animation
from retime.scene import ChannelRef, Target
from retime.warp import TimeRange, TimeWarp
from scenefiles import SceneFile, load_scene, save_scene

#: playback speeds offered while performing
PLAYBACK_SPEEDS = (0.25, 0.5, 0.75, 1.0)


class StudioError(Exception):
    """Something the user asked for cannot be done now; the message says why."""


@dataclass(frozen=True)
class Take:
    """One performance as the studio keeps it.

    Attributes
    ----------
    t : ndarray, shape (n,)
        Performance time, seconds from the first sample, scaled back by ``speed``.
    xy : ndarray, shape (n, 2)
        Viewport pixels (2-D take) or the device's x, y (3-D take, metres).
    z : ndarray, shape (n,) or None
        Depth of a 3-D take, metres; None for a 2-D take.
    speed : float
        Playback speed the performer watched (1 = real time).
    span : TimeRange or None
        Original-time span of keys the take performs; None for the whole animation.
    overlap : float
        Seconds of original time blended on each side of ``span``.
    path : Path or None
        Where the take was recorded.

    The core sees a take as :meth:`performance` (:class:`retime.performance.Performance`).
    """

    t: np.ndarray
    xy: np.ndarray
    z: np.ndarray | None = None
    speed: float = 1.0
    span: TimeRange | None = None
    overlap: float = 0.0
    path: Path | None = None

    def performance(self, against: PerformedAgainst | None = None) -> Performance:
        """The take as the core takes it: its samples, span, overlap and playback speed (with ``against``'s view...)."""
        a = against or PerformedAgainst()
        a = replace(a, span=self.span, overlap=self.overlap if self.span is not None else None, speed=self.speed)
        return Performance(self.t, self.xy, self.z, against=a, name="take")


_SERIAL = itertools.count(1)


@dataclass(frozen=True)
class State:
    """One undoable state of the session.

    ``view`` and ``target`` are the view and target spec the state belongs
    to (undo brings them back); ``serial`` is unique per state, for caches.
    """

    base: TimeWarp | None  # timing a span take is spliced onto (None: the original timing)
    take: Take | None
    pins: tuple[tuple[int, int], ...] = ()
    suppressed: tuple[float, ...] = ()
    corr: Correspondence | None = None
    result: RetimeResult | None = None
    label: str = ""
    view: str = ""
    target: str = ""
    serial: int = field(default_factory=lambda: next(_SERIAL), compare=False)


@dataclass
class LiveMatch:
    """What a take in progress matches so far (for drawing while the pen moves).

    Attributes
    ----------
    progress : int
        Motion-path sample the pen has reached.
    pairs : list of (int, int, float)
        (motion sample, take sample, confidence) of each correspondence so far;
        take samples index ``xy``.
    xy : ndarray, shape (n, 2)
        The take so far as matched, viewport pixels.
    """

    progress: int
    pairs: list[tuple[int, int, float]] = field(default_factory=list)
    xy: np.ndarray = field(default_factory=lambda: np.zeros((0, 2)))


@dataclass
class Prepared:
    """A take matched and retimed by :meth:`Session.prepare`, not yet the session's state."""

    take: Take
    base: TimeWarp | None
    editor: CorrespondenceEditor
    corr: Correspondence
    result: RetimeResult
    path_version: int
    state_serial: int


class Session:
    """A studio session on one scene file.

    Parameters
    ----------
    scene_path : path-like
        glTF 2.0 (.gltf/.glb) or perftime .json scene.
    target : str, optional
        ``NODE`` or ``NODE@x,y,z``; default: the node that moves the most.
    animation : str, optional
        Animation name; default the first.
    view : str
        A preset (front, side, top), ``fit``, ``orbit:AZ,EL`` or a scene camera's name.
    viewport : (int, int)
        Logical viewport, pixels.
    method : str
        Correspondence method (:data:`retime.correspondence.METHODS`).
    live_method : str
        Method used while a take is drawn (cheap; the full method runs when it ends).
    samples : int
        Motion-path samples.
    """

    def __init__(
        self,
        scene_path: str | Path,
        *,
        target: str | None = None,
        animation: str | None = None,
        view: str | None = None,
        viewport: tuple[int, int] = (1280, 720),
        method: str = DEFAULT_METHOD,
        live_method: str = "minmax",
        samples: int = 4000,
    ) -> None:
        if method not in METHODS:
            raise StudioError(f"method {method!r}: expected one of {', '.join(METHODS)}")
        self.scene_path = Path(scene_path)
        self.sf: SceneFile = load_scene(self.scene_path)
        self.scene = self.sf.scene
        self.animation = self.scene.animation(animation)
        if not self.animation.channels:
            from perftime.cmd_retime import no_channels_message

            raise StudioError(f"{self.scene_path}: {no_channels_message(self.scene, self.animation)}")
        self.viewport = (int(viewport[0]), int(viewport[1]))
        self.method = method
        self.live_method = live_method
        self.n_samples = int(samples)
        self.candidates = self._candidates()
        if target:
            self.target: Target = parse_target(self.scene, target)
        elif self.candidates:
            self.target = choose_target(self.scene, self.animation)
        elif not any(c.spatial for c in self.animation.channels):  # weights or a material only, as retime does
            c = self.animation.channels[0]
            self.target = Target(c.node, channel=ChannelRef(c.node, c.path))
        else:
            raise StudioError(f"{self.scene_path}: nothing in animation {self.animation.name!r} moves")
        self.target_spec = target or self.target.spec(self.scene)
        try:  # the default view: values for a channel's values, front for a point
            view = view_spec_for(self.target, view, self.scene)
        except RetimeError as exc:
            raise StudioError(str(exc)) from None
        self.view_spec = view
        self._undo: list[State] = []
        self._redo: list[State] = []
        self.path_version = 0
        self.state = State(None, None, label="opened", view=view, target=self.target_spec)
        self.saved_state: State | None = self.state
        self.last_saved: Path | None = None
        self._recompute_path()

    # ------------------------------------------------------------------ scene and view
    def _candidates(self) -> list[str]:
        """Names of nodes whose origin the animation moves (with two keys or more)."""
        out = []
        for i, nd in enumerate(self.scene.nodes):
            tg = Target(i)
            try:
                drv = self.scene.driving_channels(tg, self.animation)
            except RetimeError:  # pragma: no cover - defensive: a node the scene model cannot evaluate
                continue
            if any(c.curve.n_keys >= 2 for c in drv) and nd.camera is None:
                out.append(nd.name)
        return out

    @property
    def target_name(self) -> str:
        return self.target.label(self.scene)  # a node's name, Cube.weights, or a pointer

    def view_specs(self) -> list[str]:
        """Views to offer: presets, the suggested (best-fit plane) view, an orbit view, the scene's cameras."""
        orbit = self.view_spec if self.view_spec.startswith("orbit:") else "orbit:30,20"
        if not self.target.spatial:  # a channel's values: no camera sees them
            return [VALUES] + list(PRESETS) + ["fit", orbit]
        cams = [nd.name for nd in self.scene.nodes if nd.camera is not None]
        return list(PRESETS) + ["fit", orbit] + cams

    def view_factory(self, world: np.ndarray):
        return make_view(self.scene, self.view_spec, world, self.viewport[0], self.viewport[1], self.animation)

    def _recompute_path(self) -> None:
        self.path_version += 1
        self.motion: MotionPath = motion_path(self.scene, self.animation, self.target, self.view_factory, self.n_samples)
        if not self.motion.arc[-1] > 0:
            raise StudioError(
                f"target {self.target_name!r} does not move in view {self.view_spec!r}; choose another view or target"
            )
        chans = self.scene.target_channels(self.target, self.animation)
        self.key_times = np.unique(np.concatenate([c.curve.times for c in chans]))
        self.key_index = np.searchsorted(self.motion.t, self.key_times).clip(0, len(self.motion.t) - 1)
        self.u = feature_gap(self.motion)
        self._identity = TimeWarp(self.key_times[[0, -1]], self.key_times[[0, -1]])
        self._editor: CorrespondenceEditor | None = None
        self._editor_state: State | None = None

    def set_view(self, spec: str) -> None:
        """Change the view (undoable); a take drawn in the old view keeps its timing but is not editable here."""
        if spec == self.view_spec:
            return
        old = self.view_spec
        self.view_spec = spec
        try:
            self._recompute_path()
        except (RetimeError, StudioError) as exc:
            self.view_spec = old
            self._recompute_path()
            raise StudioError(f"view {spec!r}: {exc}") from None
        keep = self.warp if self.state.result is not None else self.state.base
        self._push(State(keep, None, result=self.state.result, label=f"view {spec}"))

    def set_target(self, spec: str) -> None:
        """Retarget (undoable: undo brings the old target back with its timing); the new one starts from its original timing."""
        if spec == self.target_spec:
            return
        old_t, old_spec, old_view = self.target, self.target_spec, self.view_spec
        try:
            self.target = parse_target(self.scene, spec)
            self.target_spec = spec
            # a view the new target cannot be seen in gives way to its default (values, or front for a point)
            try:
                keep = not (self.target.spatial and self.view_spec == VALUES)
                self.view_spec = view_spec_for(self.target, self.view_spec if keep else None, self.scene)
            except RetimeError:
                self.view_spec = view_spec_for(self.target, None, self.scene)
            self._recompute_path()
        except (RetimeError, StudioError) as exc:
            self.target, self.target_spec, self.view_spec = old_t, old_spec, old_view
            self._recompute_path()
            raise StudioError(f"target {spec!r}: {exc}") from None
        self._push(State(None, None, label=f"target {spec}"))

    def _sync_to_state(self) -> None:
        """After undo/redo: bring back the state's view and target."""
        st = self.state
        if (st.view and st.view != self.view_spec) or (st.target and st.target != self.target_spec):
            if st.target:
                self.target = parse_target(self.scene, st.target)
                self.target_spec = st.target
            if st.view:
                self.view_spec = st.view
            self._recompute_path()

    def candidate_paths(self, n: int = 400) -> dict[str, np.ndarray]:
        """Every movable node's path in the current view, ``{name: (n, 2) pixels}`` (for picking)."""
        out = {}
        t = np.linspace(self.animation.start, self.animation.end, n)
        for name in self.candidates:
            try:
                w = self.scene.world_points(Target(self.scene.node_index(name)), t, self.animation)
                out[name] = self.motion.view.project(w)
            except RetimeError:  # a node the scene model cannot evaluate is not offered
                continue
        return out

    def pick_target(self, xy: tuple[float, float], radius: float = 12.0) -> str | None:
        """The movable node whose path passes nearest ``xy`` (viewport pixels), within ``radius``."""
        best, bd = None, radius
        for name, pts in self.candidate_paths().items():
            d = float(np.min(np.hypot(pts[:, 0] - xy[0], pts[:, 1] - xy[1])))
            if d < bd:
                best, bd = name, d
        return best

    # ------------------------------------------------------------------ timing
    @property
    def result(self) -> RetimeResult | None:
        return self.state.result

    def fit_warnings(self) -> list[str]:
        """What looks wrong with how the current take fits the path (:func:`retime.retime.fit_warnings`).

        The same test ``perftime retime`` refuses a take by (exit 3); empty
        when there is no take or nothing looks wrong.
        """
        from retime.retime import fit_warnings

        return fit_warnings(self.state.result) if self.state.result is not None else []

    @property
    def warp(self) -> TimeWarp:
        """Original time -> current time."""
        if self.state.result is not None:
            return self.state.result.warp
        if self.state.base is not None:
            return self.state.base
        return self._identity

    def current_key_times(self) -> np.ndarray:
        """The target's key times under the current timing, seconds, shape (k,)."""
        return self.warp(self.key_times)

    def current_animation(self):
        """The animation with the current timing (the original before any take)."""
        return self.state.result.animation if self.state.result is not None else self.animation

    def current_scene(self):
        return self.state.result.scene if self.state.result is not None else self.scene

    def position(self, t: float, retimed: bool = True) -> np.ndarray:
        """The target's screen position at time ``t`` (s) of the current (or the original) animation, shape (2,)."""
        anim = self.current_animation() if retimed else self.animation
        scene = self.current_scene() if retimed else self.scene
        w = scene.world_points(self.target, np.array([float(t)]), anim)
        return self.motion.view.project(w)[0]

    def time_range(self, retimed: bool = True) -> TimeRange:
        """First and last key time of the target, seconds."""
        k = self.current_key_times() if retimed else self.key_times
        return TimeRange(float(k[0]), float(k[-1]))

    # ------------------------------------------------------------------ takes
    def span_limits(self, span: tuple[float, float] | None, overlap: float) -> tuple[int, int]:
        """Motion-path samples ``(i0, i1)`` a take of ``span`` (with ``overlap``) performs.

        The same samples :func:`retime.partial.span_motion` picks, so the
        correspondence of a span take indexes what the retiming uses.
        """
        if span is None:
            return 0, len(self.motion.t) - 1
        from retime.partial import span_motion

        lo = max(span[0] - overlap, float(self.key_times[0]))
        hi = min(span[1] + overlap, float(self.key_times[-1]))
        sub, i0 = span_motion(self.motion, lo, hi)
        return i0, i0 + len(sub.t) - 1

    def take_motion(self, take: Take | None = None) -> tuple[MotionPath, int]:
        """The motion path (or sub-path) ``take`` performs and its first sample's index in the full path."""
        take = take or self.state.take
        if take is None or take.span is None:
            return self.motion, 0
        i0, i1 = self.span_limits(take.span, take.overlap)
        return sub_motion(self.motion, i0, i1), i0

    def take_performance(self, take: Take) -> Performance:
        """``take`` as the core takes it, with what it was performed against (this session's view, viewport...)."""
        return take.performance(self.performed_against(take.span, take.overlap))

    def take_timing(self, take: Take) -> TimingPath:
        """The timing path ``take`` gives (as retiming builds it: :func:`retime.performance.timing_path`)."""
        opts = self._options(take)
        return timing_path(self.take_performance(take), self.take_motion(take)[0], opts.take3d, opts.smoothing).timing

    def make_take(self, samples: np.ndarray, *, speed: float = 1.0, span: tuple[float, float] | None = None,
                  overlap: float = 0.0, path: Path | None = None, three_d: bool = False) -> Take:
        """A :class:`Take` from captured samples (SAMPLE_DTYPE, host seconds, viewport pixels or metres)."""
        s = performance_span(samples)
        if s.shape[0] < 2:
            raise StudioError(f"the take has {s.shape[0]} usable sample(s); draw along the path")
        if not (0 < speed <= 4):
            raise StudioError(f"playback speed {speed}: expected 0 < speed <= 4")
        p = Performance.from_samples(s, name="take", speed=float(speed), three_d=three_d)
        if span is not None:
            a, b = float(span[0]), float(span[1])
            if not b > a:
                raise StudioError(f"span {a:g}..{b:g} s: the end must come after the start")
            span = TimeRange(a, b)
        return Take(p.t, p.xy, p.z, float(speed), span, float(max(overlap, 0.0)), path)

    def _options(self, take: Take) -> RetimeOptions:
        """How the studio retimes ``take``: its method; a take with depth flattened onto its plane, so it is edited
        like a sketch (``take3d=project``)."""
        return RetimeOptions(method=self.method, take3d="project" if take.z is not None else "ignore")

    def _retime(self, take: Take, corr: Correspondence | None, base: TimeWarp | None) -> RetimeResult:
        perf = self.take_performance(take)
        if take.span is None:
            return retime_animation(self.scene, self.animation, self.target, perf, self._options(take),
                                    view_factory=self.view_factory, correspondence=corr, motion=self.motion)
        from retime.partial import retime_span

        b = base if base is not None else self._identity
        r = retime_span(self.scene, self.animation, self.target, perf, b, self._options(take),
                        view_factory=self.view_factory, motion=self.motion, correspondence=corr)
        if r.span is not None and r.span.i0 != self.take_motion(take)[1]:  # pragma: no cover - a bug
            raise StudioError("internal: the retake's sub-path and the retiming's differ; please report this")
        return r

    def perform(self, take: Take) -> RetimeResult:
        """Match and retime a finished take (undoable); returns the result."""
        return self.commit(self.prepare(take))

    def prepare(self, take: Take) -> "Prepared":
        """Match and retime ``take`` without changing the session (safe to run on a worker thread
        as long as nothing else changes the session meanwhile); :meth:`commit` makes it the current state."""
        base = None
        if take.span is not None:
            base = self.warp  # the timing the span is spliced onto
        ed = CorrespondenceEditor(self.take_motion(take)[0], self.take_timing(take), self.method, self.u)
        corr = ed.correspondence
        result = self._retime(take, corr, base)
        return Prepared(take, base, ed, corr, result, self.path_version, self.state.serial)

    def commit(self, prep: "Prepared") -> RetimeResult:
        """Make a prepared take the current (undoable) state; refused if the session changed since."""
        if prep.path_version != self.path_version or prep.state_serial != self.state.serial:
            raise StudioError("the view, target or timing changed while the take was matched; perform it again")
        take = prep.take
        label = "take" if take.span is None else f"retake {take.span[0]:g}-{take.span[1]:g} s"
        self._push(State(prep.base, take, corr=prep.corr, result=prep.result, label=label))
        self._editor, self._editor_state = prep.editor, self.state
        return prep.result

    # ------------------------------------------------------------------ live matching
    def live_match(self, xy: np.ndarray, t: np.ndarray, prev: int = 0, span: tuple[int, int] | None = None) -> LiveMatch:
        """Match a take in progress against the path up to where the pen is.

        Parameters
        ----------
        xy : ndarray, shape (n, 2)
            The take so far, viewport pixels.
        t : ndarray, shape (n,)
            Its times, seconds.
        prev : int
            Progress found last time (motion sample); the search goes forward from it.
        span : (int, int), optional
            Motion samples the take performs (a partial retake).
        """
        i0, i1 = span if span is not None else (0, len(self.motion.t) - 1)
        prev = min(max(prev, i0), i1)
        scr, arc = self.motion.screen, self.motion.arc
        # how far along: nearest path sample to the pen, searched a little back and well ahead of the last one
        L = arc[i1] - arc[i0]
        lo = int(np.searchsorted(arc, arc[prev] - 0.05 * L))
        hi = int(np.searchsorted(arc, arc[prev] + 0.25 * L, side="right"))
        lo, hi = max(lo, i0), min(max(hi, prev + 1), i1)
        p = xy[-1]
        seg = scr[lo : hi + 1]
        progress = lo + int(np.argmin((seg[:, 0] - p[0]) ** 2 + (seg[:, 1] - p[1]) ** 2))
        progress = max(progress, prev)
        live = LiveMatch(progress, xy=xy)
        if xy.shape[0] < 4 or progress - i0 < 3:
            return live
        sub = sub_motion(self.motion, i0, progress)
        try:
            tp = timing_path(Performance(t, xy, name="take"), sub, "ignore").timing
            corr = correspond(self.live_method, sub, tp, self.u)
        except RetimeError:  # a few samples in: nothing to match yet
            return live
        live.pairs = [(i0 + q.motion, q.timing, float(q.confidence)) for q in corr.pairs]
        return live

    # ------------------------------------------------------------------ editing the match
    @property
    def editor(self) -> CorrespondenceEditor:
        """The correspondence editor of the current take."""
        st = self.state
        if st.take is None:
            raise StudioError("no take yet: perform first (P)")
        if self._editor is None or self._editor_state is not st:
            ed = CorrespondenceEditor(self.take_motion()[0], self.take_timing(st.take), self.method, self.u)
            ed.restore(st.pins, st.suppressed, st.corr)
            self._editor, self._editor_state = ed, st
        return self._editor

    def pairs(self) -> list[tuple[int, int, float, bool]]:
        """Current correspondences as (full motion sample, take sample, confidence, pinned)."""
        st = self.state
        if st.take is None or st.corr is None:
            return []
        _, i0 = self.take_motion()
        return [(i0 + p.motion, p.timing, float(p.confidence), bool(p.pinned)) for p in st.corr.pairs]

    def _edited(self, label: str) -> None:
        ed = self.editor
        corr = ed.correspondence
        result = self._retime(self.state.take, corr, self.state.base)
        pins, suppressed, _ = ed.snapshot()
        self._push(State(self.state.base, self.state.take, pins, suppressed, corr, result, label))
        self._editor_state = self.state

    def _edit(self, fn, label: str) -> Any:
        ed = self.editor
        saved = ed.snapshot()
        try:
            out = fn(ed)
            self._edited(label)
        except (RetimeError, StudioError) as exc:
            ed.restore(*saved)
            raise StudioError(str(exc)) from None
        return out

    def _local(self, m: int | None) -> int | None:
        if m is None:
            return None
        mm, i0 = self.take_motion()
        k = int(m) - i0
        if not 0 <= k < len(mm.t):
            raise StudioError("that point of the path is outside the span this take performs")
        return k

    def add_pair(self, motion_sample: int, take_sample: int) -> int:
        """Pin full-path sample ``motion_sample`` to take sample ``take_sample``; returns its number."""
        m = self._local(motion_sample)
        return self._edit(lambda ed: ed.add(m, int(take_sample)), "add correspondence")

    def move_pair(self, number: int, motion_sample: int | None = None, take_sample: int | None = None) -> int:
        """Move correspondence ``number`` on the path and/or the take; it becomes pinned."""
        m = self._local(motion_sample)
        return self._edit(lambda ed: ed.move(int(number), m, take_sample), f"move {number}")

    def remove_pair(self, number: int) -> None:
        """Delete correspondence ``number`` (the rest is matched again)."""
        self._edit(lambda ed: ed.remove(int(number)), f"delete {number}")

    def set_method(self, method: str) -> None:
        """Change the matching method; re-matches the current take (keeping pins)."""
        if method not in METHODS:
            raise StudioError(f"method {method!r}: expected one of {', '.join(METHODS)}")
        self.method = method
        if self.state.take is not None:
            ed = self.editor
            ed.method = method
            ed.recompute()
            self._edit(lambda e: None, f"method {method}")

    # ------------------------------------------------------------------ undo
    def _push(self, st: State) -> None:
        st = replace(st, view=self.view_spec, target=self.target_spec, serial=st.serial)
        self._undo.append(self.state)
        del self._undo[:-200]
        self._redo.clear()
        self.state = st

    def can_undo(self) -> bool:
        return bool(self._undo)

    def can_redo(self) -> bool:
        return bool(self._redo)

    def undo(self) -> str:
        """Go back one step; returns what was undone."""
        if not self._undo:
            raise StudioError("nothing to undo")
        self._redo.append(self.state)
        label = self.state.label
        self.state = self._undo.pop()
        self._sync_to_state()
        return label

    def redo(self) -> str:
        """Redo the last undone step; returns what was redone."""
        if not self._redo:
            raise StudioError("nothing to redo")
        self._undo.append(self.state)
        self.state = self._redo.pop()
        self._sync_to_state()
        return self.state.label

    # ------------------------------------------------------------------ saving
    @property
    def unsaved(self) -> bool:
        """A retiming would be lost: the newest state with a result (this one, or one undo can bring back) is not saved."""
        for st in [self.state, *reversed(self._undo)]:
            if st.result is not None:
                return st is not self.saved_state
        return False

    def default_output(self) -> Path:
        """``SCENE-retimed.EXT`` beside the scene."""
        p = self.scene_path
        return p.with_name(f"{p.stem}-retimed{p.suffix}")

    def save(self, out: str | Path | None = None, *, force: bool = False) -> Path:
        """Write the retimed scene (atomically; never over an input unless ``force``)."""
        if self.state.result is None:
            raise StudioError("nothing to save yet: perform a take first")
        o = Path(out) if out is not None else self.default_output()
        r = self.state.result
        if not force and o.resolve() in [p.resolve() for p in self.sf.input_files()]:
            raise StudioError(f"{o}: that is an input file; the studio never saves over it "
                              "(start it with -o OTHER, or -o THIS --force to allow)")
        try:
            path = save_scene(self.sf, r.scene, o, r.channels, force=force)
        except RetimeError as exc:
            raise StudioError(f"saving {o}: {exc}") from None
        except OSError as exc:
            raise StudioError(f"saving {o}: {exc.strerror or exc}") from None
        self.saved_state = self.state
        self.last_saved = path
        return path

    def takes_dir(self) -> Path:
        """Where takes are recorded: ``SCENE.takes/`` beside the scene."""
        return self.scene_path.with_name(self.scene_path.stem + ".takes")

    def next_take_path(self, folder: Path | None = None) -> Path:
        """The next free ``take-NNN.perf`` in ``folder`` (default :meth:`takes_dir`)."""
        d = Path(folder) if folder is not None else self.takes_dir()
        n = 1
        if d.is_dir():
            nums = []
            for f in d.glob("take-*.perf"):
                try:
                    nums.append(int(f.stem.split("-")[1]))
                except (IndexError, ValueError):
                    pass
            n = max(nums, default=0) + 1
        return d / f"take-{n:03d}.perf"

    def recording_header(self, take_span: tuple[float, float] | None = None, overlap: float = 0.0) -> dict[str, Any]:
        """What a recorded take was performed against (goes into its header).

        A partial retake records its span and overlap (original seconds): it
        times only those keys, on top of the timing the session had then.
        """
        return self.performed_against(take_span, overlap).to_header()

    def performed_against(self, take_span: tuple[float, float] | None = None,
                          overlap: float = 0.0) -> PerformedAgainst:
        """The scene, target, view, viewport (and span) a take is performed against, as one value."""
        return PerformedAgainst(
            scene=str(self.scene_path.resolve()), target=self.target_spec, view=self.view_spec,
            viewport=(int(self.viewport[0]), int(self.viewport[1])), animation=self.animation.name,
            span=TimeRange.of(take_span) if take_span else None,
            overlap=float(overlap) if take_span else None, method=self.method,
        )

    def export_take(self, out: str | Path, *, overwrite: bool = False) -> Path:
        """Write the current take as a performance CSV (t in seconds scaled to full speed, x, y[, z])."""
        from capture.samples import FLAG_CONTACT, FLAG_IN_RANGE, FLAG_VALID, empty_samples
        from replay.csvfile import write_performance_csv

        take = self.state.take
        if take is None:
            raise StudioError("no take to export: perform first")
        s = empty_samples(take.t.shape[0])
        s["t"] = take.t
        s["x"], s["y"] = take.xy[:, 0], take.xy[:, 1]
        if take.z is not None:
            s["z"] = take.z
        s["flags"] = FLAG_VALID | FLAG_IN_RANGE | FLAG_CONTACT
        o = Path(out)
        # the same description a recorded take carries, so 'perftime retime' reads view, viewport and span back
        hdr = self.performed_against(take.span, getattr(take, "overlap", 0.0) or 0.0).to_header()
        hdr["note"] = "exported from the studio; times scaled to full speed"
        write_performance_csv(o, s, overwrite=overwrite, header=hdr)
        return o

    def summary(self) -> dict[str, Any]:
        """JSON-ready facts about the current state (for tests and the status line)."""
        r = self.state.result
        return {
            "scene": str(self.scene_path),
            "target": self.target_name,
            "view": self.view_spec,
            "method": self.method,
            "keys_old": self.key_times.tolist(),
            "keys_new": self.current_key_times().tolist(),
            "correspondences": len(self.pairs()),
            "deviation_px": None if r is None else r.deviation.get("max_pixels"),
            "state": self.state.label,
            "saved": str(self.last_saved) if self.last_saved else None,
        }

    # ------------------------------------------------------------------ studio helpers: undo depth, taps, ease
    def undo_depth(self) -> int:
        """How many steps :meth:`undo` can go back."""
        return len(self._undo)

    def redo_depth(self) -> int:
        """How many steps :meth:`redo` can go forward."""
        return len(self._redo)

    def expected_taps(self) -> np.ndarray:
        """The original key times of the target one tap each is expected for, seconds, shape (k,)
        (:func:`retime.taps.expected_taps`, mode ``keys``)."""
        from retime.taps import expected_taps

        return expected_taps(self.scene, self.animation, self.target, "keys")

    def apply_taps(self, taps: np.ndarray, *, name: str = "taps") -> Any:
        """Move the target's keys onto ``taps`` (undoable), as ``perftime retime SCENE TAPS --taps`` does.

        Parameters
        ----------
        taps : ndarray, shape (k,)
            Tap times, seconds, any origin (the first lands on the first key's time),
            one per :meth:`expected_taps`, strictly increasing.
        name : str
            What the taps are called in messages.

        Returns
        -------
        perftime.studio.results.TappedResult

        Raises
        ------
        StudioError
            Too few or too many taps (saying how many were expected), taps going backwards.
        """
        from perftime.studio.results import TappedResult
        from retime.retime import RetimeOptions, apply_warp
        from retime.taps import tap_timing

        try:
            tt = tap_timing(self.scene, self.animation, self.target, np.asarray(taps, dtype=np.float64), "keys",
                            motion=self.motion, name=name)
            a = apply_warp(self.scene, self.animation, self.target, tt.warp, RetimeOptions(), motion=self.motion)
        except RetimeError as exc:
            raise StudioError(str(exc)) from None
        r = TappedResult(a.scene, a.animation, a.channels, tt.warp, a.keys, a.deviation, a.notes, tt)
        self._push(State(None, None, result=r, label=f"taps ({tt.taps.shape[0]})"))
        return r

    def ease_prepared(self, prep: "Prepared", output: str | Path | None = None) -> "Prepared":
        """``prep`` with its keys eased from the take's speed (``perftime retime --ease``).

        ``output`` (default :meth:`default_output`) is where the result will be
        saved: glTF CUBICSPLINE keys ease only into a perftime ``.json`` scene.

        Raises
        ------
        StudioError
            No key of the target can ease (LINEAR, STEP, CUBICSPLINE into glTF).
        """
        from perftime.cli import UserError
        from perftime.taps_ease import ease_result

        out = Path(output) if output is not None else self.default_output()
        try:
            eased = ease_result(prep.result, self.target, None, str(out))
        except (RetimeError, UserError) as exc:
            raise StudioError(str(exc)) from None
        return replace(prep, result=eased)


__all__ = ["Session", "Take", "State", "LiveMatch", "Prepared", "StudioError", "PLAYBACK_SPEEDS"]
