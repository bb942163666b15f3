"""A take as the core receives it: :class:`Performance`, and :func:`timing_path`, the one way to its timing path.

Every front end (``perftime retime``, the studio, the correspondence
editor, the Blender add-on) hands a take to the core as a
:class:`Performance`: its samples (seconds; viewport pixels, or metres for
a take with depth) and :class:`PerformedAgainst` — the scene, target, view,
viewport, span, overlap and playback speed it was performed against.
:class:`PerformedAgainst` is also what a recording's header says about the
take (:meth:`PerformedAgainst.to_header`, :meth:`PerformedAgainst.from_header`;
:mod:`replay.context` re-exports it), so a field written is a field read.

:func:`timing_path` turns a performance into the :class:`~retime.paths.TimingPath`
a retiming matches, and decides there, once, whether the take is a 2-D
sketch or a 3-D take (:mod:`retime.take3d`).

Header layout (docs/recording-format.md)::

    {"scene": ..., "target": ..., "view": ..., "viewport": [W, H], "playback_speed": s,
     "extra": {"studio": {"animation": ..., "span": [a, b] | null,
                          "overlap": s | null, "method": ...}}}

Files exported by the studio before this type existed kept the same facts
under a ``"studio_export"`` object; they are read too.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from typing import Any, Callable

import numpy as np

from retime.errors import PerformanceError
from retime.paths import MotionPath, TimingPath
from retime.warp import TimeRange

#: Gaussian width, samples, a take is smoothed with for its arc length (:attr:`retime.options.RetimeOptions.smoothing`)
SMOOTHING = 1.5


def _str(v: Any) -> str | None:
    return v if isinstance(v, str) and v else None


@dataclass(frozen=True)
class PerformedAgainst:
    """The scene, target, view and viewport a take was performed against (every field optional).

    Attributes
    ----------
    scene : str or None
        Path of the scene file.
    target : str or None
        ``NODE`` or ``NODE@x,y,z``, as ``--target`` takes it.
    view : str or None
        A view spec, as ``--view`` takes it.
    viewport : (int, int) or None
        Width and height in pixels the path was shown at.
    animation : str or None
        Which animation.
    span : TimeRange or None
        A partial retake: the keys' times (s, original timing) it retimes.
    overlap : float or None
        A partial retake's blend at each seam (s).
    method : str or None
        The matching method the studio used.
    speed : float or None
        Playback speed the performer watched (1 = real time); the take's
        times are already scaled back to full speed.
    """

    scene: str | None = None
    target: str | None = None
    view: str | None = None
    viewport: tuple[int, int] | None = None
    animation: str | None = None
    span: TimeRange | None = None
    overlap: float | None = None
    method: str | None = None
    speed: float | None = None

    def __post_init__(self) -> None:
        if self.span is not None and not isinstance(self.span, TimeRange):
            object.__setattr__(self, "span", TimeRange.of(self.span))

    @property
    def partial(self) -> bool:
        """A partial retake (times only the keys of ``span``)."""
        return self.span is not None

    def to_header(self) -> dict[str, Any]:
        """The header fields (merged into a recording header or a CSV's header line)."""
        out: dict[str, Any] = {
            "scene": self.scene,
            "target": self.target,
            "view": self.view,
            "viewport": list(self.viewport) if self.viewport else None,
            "extra": {"studio": {"animation": self.animation, "span": list(self.span) if self.span else None,
                                 "overlap": self.overlap if self.span else None, "method": self.method}},
        }
        if self.speed is not None:
            out["playback_speed"] = float(self.speed)
        return out

    @classmethod
    def from_header(cls, header: dict | None, source: str = "") -> "PerformedAgainst":
        """Read it from a recording header (native or CSV); missing fields are None.

        Parameters
        ----------
        header : dict or None
        source : str
            The file, for messages.

        Raises
        ------
        PerformanceError
            A field that is there but malformed (a viewport that is not two positive integers, a bad span,
            a playback speed that is not a positive number).
        """
        h = header if isinstance(header, dict) else {}
        legacy = h.get("studio_export") if isinstance(h.get("studio_export"), dict) else {}
        extra = h.get("extra") if isinstance(h.get("extra"), dict) else {}
        studio = extra.get("studio") if isinstance(extra.get("studio"), dict) else {}

        def pick(key: str, *places: dict) -> Any:
            for d in places:
                if d.get(key) is not None:
                    return d[key]
            return None

        def number(v: Any) -> bool:
            return isinstance(v, (int, float)) and not isinstance(v, bool)

        where = f"{source}: header" if source else "header"
        vp = pick("viewport", h, legacy)
        viewport = None
        if vp is not None:
            ok = isinstance(vp, (list, tuple)) and len(vp) == 2 and all(
                number(v) and v > 0 and float(v).is_integer() for v in vp)
            if not ok:
                raise PerformanceError(f"{where} viewport {vp!r}: expected [WIDTH, HEIGHT], two positive whole numbers")
            viewport = (int(vp[0]), int(vp[1]))
        sp = pick("span", studio, legacy)
        span = None
        if sp is not None:
            ok = isinstance(sp, (list, tuple)) and len(sp) >= 2 and all(number(v) and math.isfinite(v) for v in sp[:2])
            if not ok or not sp[0] < sp[1]:
                raise PerformanceError(f"{where} span {sp!r}: expected [FIRST, LAST], two key times in seconds, "
                                       "first < last")
            span = TimeRange(float(sp[0]), float(sp[1]))
        ov = pick("overlap", studio, legacy)
        sv = h.get("playback_speed")
        if sv is not None and not (number(sv) and math.isfinite(sv) and sv > 0):
            raise PerformanceError(f"{where} playback_speed {sv!r}: expected a positive number")
        return cls(
            scene=_str(pick("scene", h, legacy)),
            target=_str(pick("target", h, legacy)),
            view=_str(pick("view", h, legacy)),
            viewport=viewport,
            animation=_str(pick("animation", studio, legacy)),
            span=span,
            overlap=float(ov) if number(ov) else None,
            method=_str(pick("method", studio, legacy)),
            speed=float(sv) if sv is not None else None,
        )


@dataclass(frozen=True, eq=False)
class Performance:
    """One take: its samples and what it was performed against.

    Attributes
    ----------
    t : ndarray, shape (n,)
        Sample times, seconds, any origin, at full speed (a take performed
        while the animation played at 0.5x has had its times halved).
    xy : ndarray, shape (n, 2)
        Positions, viewport pixels (origin top-left, y down); for a take
        with depth the device's x, y, metres (camera frame, OpenCV
        convention: x right, y down, z forward).
    z : ndarray, shape (n,), or None
        Depth of a 3-D take, metres, NaN where a sample has none; None for
        a 2-D take.
    pressure : ndarray, shape (n,), or None
        Pen pressure 0..1, where the device has it (not used for timing).
    against : PerformedAgainst
        View, viewport, span, overlap, playback speed...
    name : str
        What to call the take in messages (usually its file).
    """

    t: np.ndarray
    xy: np.ndarray
    z: np.ndarray | None = None
    pressure: np.ndarray | None = None
    against: PerformedAgainst = field(default_factory=PerformedAgainst)
    name: str = "performance"

    @classmethod
    def from_samples(cls, samples: np.ndarray, against: PerformedAgainst | None = None, *, name: str = "performance",
                     speed: float | None = None, three_d: bool = True) -> "Performance":
        """A performance from captured samples (a structured array with fields ``t``, ``x``, ``y``, ``z``, ``pressure``).

        Parameters
        ----------
        samples : ndarray, shape (n,)
            ``capture.samples.SAMPLE_DTYPE`` or any structured array with
            ``t``, ``x`` and ``y`` fields (seconds, pixels or metres); a
            ``z`` field gives depth, a ``pressure`` field pressure.
        against : PerformedAgainst, optional
        name : str
        speed : float, optional
            The playback speed the take was performed at, when its times are
            still the performer's: they become seconds from the first sample
            at full speed, ``(t - t[0]) * speed`` (and ``against.speed`` is
            set).  None: the times are used as they are.
        three_d : bool
            Keep ``z`` (when it has a finite value); False: a 2-D take whatever ``z`` holds.
        """
        names = samples.dtype.names or ()
        for f in ("t", "x", "y"):
            if f not in names:
                raise PerformanceError(f"{name}: samples have no {f!r} field; expected t, x, y[, z][, pressure]")
        against = against or PerformedAgainst()
        t = np.asarray(samples["t"], dtype=np.float64)
        if speed is not None:
            if not (0 < speed <= 4):
                raise PerformanceError(f"{name}: playback speed {speed}: expected 0 < speed <= 4")
            t = (t - float(t[0])) * speed if t.size else t
            against = replace(against, speed=float(speed))
        xy = np.column_stack([samples["x"], samples["y"]]).astype(np.float64)
        z = None
        if three_d and "z" in names:
            z = np.asarray(samples["z"], dtype=np.float64)
            if not np.any(np.isfinite(z)):
                z = None  # a device without depth (NaN in every sample)
        pressure = np.asarray(samples["pressure"], dtype=np.float64) if "pressure" in names else None
        return cls(t, xy, z, pressure, against, name)

    @property
    def span(self) -> TimeRange | None:
        """The span of keys a partial retake times (``against.span``)."""
        return self.against.span

    @property
    def overlap(self) -> float:
        """A partial retake's blend at each seam, seconds (0 when not given)."""
        return float(self.against.overlap or 0.0)

    def retake(self, span: tuple[float, float] | TimeRange, overlap: float = 0.0) -> "Performance":
        """The same samples as a partial retake of ``span`` (original seconds) with ``overlap`` seconds of blend."""
        return replace(self, against=replace(self.against, span=TimeRange.of(span), overlap=float(overlap)))

    def view_factory(self, scene, animation, default_view: str = "front",
                     default_viewport: tuple[int, int] = (1280, 720)) -> Callable[[np.ndarray], Any]:
        """``world path (m, 3) -> View``: the view and viewport the take was performed in (:func:`retime.camera.make_view`)."""
        from retime.camera import make_view

        spec = self.against.view or default_view
        w, h = self.against.viewport or default_viewport

        def factory(world: np.ndarray):
            return make_view(scene, spec, world, w, h, animation)

        return factory


#: A pause longer than this (s) and than ``STILL_GAP_INTERVALS`` of the take's intervals between samples, across
#: which the pen moved no more than ``STILL_GAP_STEPS`` of its usual steps, is read as a still pen
STILL_GAP = 0.1
STILL_GAP_INTERVALS = 5.0
STILL_GAP_STEPS = 3.0
#: A shorter gap, more than this many usual intervals, across which the pen moved no more than ``HOLD_STEPS`` usual
#: steps, is a held position then a step (one sample at the earlier position one interval before the next report)
HOLD_INTERVALS = 2.5
HOLD_STEPS = 1.5
#: A pause of STILL_GAP or more across which the pen moved by under this fraction of what it covers at its pace
#: either side is read as a still pen too, however long the step that ends it
PAUSE_FRACTION = 0.25


def _before_a_quick_step(t: np.ndarray, step: np.ndarray, gap: np.ndarray, reports: int = 3) -> np.ndarray:
    """Which of the intervals ``gap`` (shape (n - 1,) bool) the pen crossed by under :data:`PAUSE_FRACTION` of its pace.

    Its pace is the faster of its speeds over the ``reports`` steps just before and just after the interval
    (``step``, shape (n - 1,), any unit; times ``t``, shape (n,), s): a pen that covers that little of the
    way it would have gone held still for most of the gap, then moved (a mouse held still reports nothing,
    and a browser that coalesces its events reports the first movement late, as one long step).  A report
    dropped while the pen moved leaves a step as long as its pace makes it.  Shape (n - 1,) bool.
    """
    m = step.shape[0]
    out = np.zeros(m, dtype=bool)
    g = np.nonzero(gap)[0]
    if g.size == 0:
        return out
    cs = np.concatenate([[0.0], np.cumsum(step)])  # (way to sample i)
    pace = np.zeros(g.shape[0])
    for lo, hi in ((g + 1, np.minimum(g + 1 + reports, m)), (np.maximum(g - reports, 0), g)):
        span = t[hi] - t[lo]
        ok = (hi > lo) & (span > 0)
        pace[ok] = np.maximum(pace[ok], (cs[hi[ok]] - cs[lo[ok]]) / span[ok])
    out[g] = step[g] < PAUSE_FRACTION * pace * (t[g + 1] - t[g])
    return out


def fill_still_gaps(t: np.ndarray, xy: np.ndarray) -> tuple[np.ndarray, np.ndarray, int]:
    """A take with the pauses of an event-driven device filled in: the pen held still, then moved.

    A mouse (and a Blender or browser pointer) reports only when it moves:
    a pen held still for half a second leaves no samples at all, and the
    next report is a step of a pixel or two.  Read as it stands, the take
    creeps across the gap at a fraction of a pixel per second, so the
    moment the pen set off (a start, a pause at a key) is lost over the
    whole gap.  Where samples are more than :data:`STILL_GAP` seconds (and
    :data:`STILL_GAP_INTERVALS` typical intervals) apart and the pen moved
    no more than :data:`STILL_GAP_STEPS` typical steps across the gap, the
    gap gets samples at the earlier position every typical interval, up to
    one interval before the next report: still, then a step, as the pen
    did.  Shorter gaps (more than 2.5 typical intervals) across which the
    pen moved no more than 1.5 typical steps are filled the same way: a mouse
    moving slowly reports each pixel when it reaches it, so its position
    holds, then steps (a straight line between the reports would put the
    pen's arrival at a turn's last pixel early and its departure late).
    So is a pause of :data:`STILL_GAP` or more across which the pen moved
    by under :data:`PAUSE_FRACTION` of what it covers at its pace either
    side, however long that step (a browser that coalesces its events
    reports a quick start from rest as one long step, after the pause).
    A gap the pen crossed with a longer jump (a tablet's pen lifted out of
    range and brought back elsewhere, a dropped report while it moved) is
    left as it is, and so is a device that reports evenly (it has no such
    gaps).

    Parameters
    ----------
    t : ndarray, shape (n,)
        Sample times, seconds, non-decreasing.
    xy : ndarray, shape (n, 2)
        Positions, any unit.

    Returns
    -------
    t, xy : ndarray, shapes (m,) and (m, 2)
        The take with the gaps filled (the input arrays themselves when none is).
    filled : int
        How many pauses (gaps longer than :data:`STILL_GAP`) were filled.
    """
    t = np.asarray(t, dtype=np.float64)
    xy = np.asarray(xy, dtype=np.float64)
    if t.shape[0] < 3:
        return t, xy, 0
    dt = np.diff(t)
    if not float(dt.max()) > HOLD_INTERVALS * max(float(dt.min()), 0.0):
        return t, xy, 0  # (no interval can be 2.5 usual ones: the usual case, a take sampled evenly)
    step = np.sqrt(np.sum(np.diff(xy, axis=0) ** 2, axis=1))
    moving = (dt > 0) & (step > 0)
    if not np.any(moving):
        return t, xy, 0
    typ_dt, typ_step = float(np.median(dt[dt > 0])), float(np.median(step[moving]))
    long_gap = dt > max(STILL_GAP, STILL_GAP_INTERVALS * typ_dt)
    gaps = np.nonzero((long_gap & ((step <= STILL_GAP_STEPS * typ_step) | _before_a_quick_step(t, step, long_gap)))
                      | ((dt > HOLD_INTERVALS * typ_dt) & (step <= HOLD_STEPS * typ_step)))[0]
    if gaps.size == 0 or not typ_dt > 0:
        return t, xy, 0
    ts, xs, at = [], [], 0
    for g in gaps.tolist():
        ts.append(t[at : g + 1])
        xs.append(xy[at : g + 1])
        k = int((t[g + 1] - t[g]) // typ_dt)
        add = t[g + 1] - typ_dt * np.arange(max(k - 1, 1), 0, -1, dtype=np.float64)
        add = add[add > t[g]]
        ts.append(add)
        xs.append(np.repeat(xy[g : g + 1], add.shape[0], axis=0))
        at = g + 1
    ts.append(t[at:])
    xs.append(xy[at:])
    return np.concatenate(ts), np.concatenate(xs), int(np.count_nonzero(dt[gaps] > STILL_GAP))


@dataclass(frozen=True)
class TakePath:
    """What :func:`timing_path` made of a performance.

    Attributes
    ----------
    timing : TimingPath
        The take's timing path (screen pixels; a 3-D take projected onto its plane, with ``world`` set).
    motion : MotionPath
        The motion path the anchors follow: the one given, or for ``match3d``
        the same path with its arc measured in 3-D.
    mode : {"ignore", "project", "match3d"}
        How the take was used: ``ignore`` is a 2-D sketch (a take without
        depth, or with its depth left out).
    notes : tuple of str
        What the user should know about it (mode used, samples left out).
    """

    timing: TimingPath
    motion: MotionPath
    mode: str
    notes: tuple[str, ...] = ()

    @property
    def three_d(self) -> bool:
        """The take is used with its depth (``project`` or ``match3d``)."""
        return self.mode != "ignore"


def timing_path(performance: Performance, motion: MotionPath, take3d: str = "auto",
                smoothing: float = SMOOTHING) -> TakePath:
    """The timing path of a take, deciding once whether it is a 2-D sketch or a 3-D take.

    Parameters
    ----------
    performance : Performance
    motion : MotionPath
        The motion path (or sub-path, for a partial retake) the take is
        matched to; a 3-D take is placed over it on screen.
    take3d : {"auto", "project", "match3d", "ignore"}
        :attr:`retime.options.RetimeOptions.take3d`; ``auto`` is ``match3d``
        when (nearly) every sample has a finite z, else a 2-D sketch.
    smoothing : float
        Gaussian width, samples, for the take's arc length.

    Returns
    -------
    TakePath

    Raises
    ------
    PerformanceError
        Too few samples, times going backwards, a take that never moves, a
        3-D mode asked of a take without depth.
    """
    from retime import take3d as t3

    mode = t3.resolve_mode(take3d, performance.z)
    name = performance.name
    if mode == "ignore":
        t, xy = np.asarray(performance.t, dtype=np.float64), np.asarray(performance.xy, dtype=np.float64)
        notes = []
        if t.ndim == 1 and xy.shape == (t.shape[0], 2) and np.all(np.isfinite(t)) and np.all(np.diff(t) >= 0):
            t, xy, filled = fill_still_gaps(t, xy)
            if filled:
                notes.append(f"{filled} pause(s) without samples read as the pen held still "
                             "(a mouse reports only when it moves)")
        timing = TimingPath.from_arrays(t, xy, smoothing, name)
        if performance.z is not None and t3.depth_fraction(performance.z) > 0:
            notes.append("take3d: ignore — the take's depth left out; x, y used as a sketch in pixels")
        return TakePath(timing, motion, mode, tuple(notes))
    xyz = np.column_stack([np.asarray(performance.xy, dtype=np.float64).reshape(-1, 2),
                           np.asarray(performance.z, dtype=np.float64).reshape(-1)])
    timing, _proj, notes = t3.timing_path_3d(performance.t, xyz, motion, mode, smoothing, name)
    # a match3d take's anchors follow the path in space on both sides (the take's arc is its 3-D arc)
    anchor_motion = t3.with_world_arc(motion) if mode == "match3d" else motion
    return TakePath(timing, anchor_motion, mode, tuple(notes))


__all__ = ["SMOOTHING", "PerformedAgainst", "Performance", "TakePath", "fill_still_gaps", "timing_path"]
