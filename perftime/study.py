"""The paper's study, simulated: its scenes, a population of subjects, their takes through a device.

Terra & Metoyer (2007, section 6) had subjects retime four scenes
(``recordings/study/``) by performing them, and scored each result against
the timing it was meant to have (:func:`retime.study_metrics.paper_error`).
This module replaces the subjects with the human performer model
(:mod:`capture.performer`):

* :func:`load_study_scenes` loads the four glTF scenes with their desired timings;
* :func:`draw_subjects` draws a seeded population of :class:`Subject`\\ s, each
  with its own :class:`~capture.performer.PerformerParams` between
  ``careful`` and ``sloppy`` (and a tempo bias: how fast the subject
  remembers the timing);
* :func:`perform_scene` has a subject perform a scene and hands the take to a
  simulated device (:data:`DEVICES`), which delivers the samples a front
  end would get;
* :func:`retime_take` retimes the scene to the take with one correspondence
  method and returns the new key times.

Devices (each starts from the performer's exact take, ``PerformedTake``):

``sim``
    :class:`capture.sim.device.SimDevice` streams the take (``performer``
    mode) with a simulated device clock (``devclock=1``: 50 ppm drift, late
    arrival, mapped back by a :class:`~capture.clock.ClockMapping`) and
    0.3 px position noise; the samples read are the take.
``mouse-sim``
    The take, performed at a mouse's 125 Hz, becomes pygame ``MOUSEMOTION``
    events (whole pixels, left button held, SDL millisecond timestamps) that
    a 60 Hz application loop hands to :meth:`capture.mouse.device.MouseDevice.feed`
    on a simulated host clock; the device maps the millisecond ticks onto the
    host clock (:class:`~capture.clock.ClockMapping`) as it does for a real
    mouse.  It opens a pygame window (``SDL_VIDEODRIVER=dummy`` when no
    driver is set).
``hid-sim``
    The take is mapped onto the active area of a simulated XP-Pen Deco L
    (a real report descriptor, :func:`capture.hid.sim.builtin_tablet`),
    encoded into HID report bytes at 200 Hz and decoded by the pen parser
    (:class:`capture.hid.pen.PenDecoder`), report times kept as a
    hid-recorder capture keeps them; millimetres are mapped back to the
    view's pixels.  The threaded hidapi transport (host stamps at read) is
    not run: it paces reports in real time, a take's length per take.
``wand-sim``
    The take is placed on a plane 0.6 m in front of a simulated webcam
    (:mod:`capture.wand.sim`, 320x240, lens distortion), a bright ball
    rendered on it at 30 frames/s and found by the blob tracker
    (:class:`capture.wand.tracking.BlobTracker`); its image position, undone
    through the camera model onto that plane, is mapped back to pixels.
    Frames where the tracker loses the ball are dropped, as a live take
    drops them.
"""

from __future__ import annotations

import json
import zlib
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any, Callable

import numpy as np

from capture.performer import CAREFUL, SLOPPY, PerformedTake, PerformerParams, perform

__all__ = [
    "STUDY_SCENES", "DEVICES", "StudyScene", "Subject", "StudyTake", "load_study_scene", "load_study_scenes",
    "draw_subjects", "subject_params", "perform_scene", "retime_take", "StudyError",
]

#: the paper's four scenes, in its order
STUDY_SCENES = ("bounce", "osu", "pencil", "jingle")
#: device simulators a subject can perform through
DEVICES = ("sim", "mouse-sim", "hid-sim", "wand-sim")
#: parameters that vary over the population (the rest are the careful preset's)
VARYING = ("lag", "lag_spread", "end_rest", "tempo_drift", "tempo_period", "dwell", "dwell_spread", "overshoot",
           "hook", "hook_time", "hesitation_rate", "hesitation", "hesitation_width", "tremor", "tremor_bandwidth",
           "wobble", "wobble_frequency", "time_jitter", "landing", "end_overshoot")


class StudyError(ValueError):
    """A study input that cannot be used (unknown scene or device, bad count)."""


def _study_dir() -> Path:
    import recordings

    return recordings.path("study")


@dataclass
class StudyScene:
    """One of the study's scenes, loaded, with its desired timing.

    Attributes
    ----------
    name : str
    title : str
    path : Path
        The glTF file.
    scene, animation, target
        As :func:`scenefiles.load_scene` and :func:`retime.retime.parse_target` give them.
    target_spec : str
        ``NODE`` or ``NODE@x,y,z``.
    view : str
        View spec the scene is performed in.
    viewport : tuple of int
        Pixels.
    initial : ndarray, shape (k,)
        Key times as keyed (the arbitrary timing), s.
    desired : ndarray, shape (k,)
        Key times the scene should get, s.
    meta : dict
        The rest of the scene's JSON.
    """

    name: str
    title: str
    path: Path
    scene: Any
    animation: Any
    target: Any
    target_spec: str
    view: str
    viewport: tuple[int, int]
    initial: np.ndarray
    desired: np.ndarray
    meta: dict = field(default_factory=dict)
    _motion: Any = field(default=None, repr=False)

    def view_factory(self) -> Callable[[np.ndarray], Any]:
        """``world path (m, 3) -> View`` as ``perftime retime --view`` builds it."""
        from retime.camera import make_view

        w, h = self.viewport
        return lambda world: make_view(self.scene, self.view, world, w, h, self.animation)

    def motion(self) -> Any:
        """The target's dense motion path in the view (cached), :class:`retime.paths.MotionPath`."""
        if self._motion is None:
            from retime.paths import motion_path
            from retime.retime import RetimeOptions

            self._motion = motion_path(self.scene, self.animation, self.target, self.view_factory(),
                                       RetimeOptions().samples)
        return self._motion

    def key_index(self) -> np.ndarray:
        """Index of each key's time in :meth:`motion`'s samples, shape (k,)."""
        m = self.motion()
        idx = np.clip(np.searchsorted(m.t, self.initial), 0, m.t.shape[0] - 1)
        if not np.allclose(m.t[idx], self.initial, rtol=0, atol=1e-6):
            raise StudyError(f"{self.name}: key times are not samples of the motion path")
        return idx


def load_study_scene(name: str, root: Path | None = None) -> StudyScene:
    """Load ``recordings/study/NAME.gltf`` with ``NAME.json`` (its target, view and desired timing).

    Raises
    ------
    StudyError
        Unknown scene; a JSON whose key count does not match the scene's.
    """
    from scenefiles import load_scene
    from retime.retime import parse_target, warp_knots

    root = Path(root) if root is not None else _study_dir()
    js = root / f"{name}.json"
    if not js.is_file():
        raise StudyError(f"unknown study scene {name!r}; expected one of {', '.join(STUDY_SCENES)} (no {js})")
    meta = json.loads(js.read_text())
    path = root / meta["scene"]
    sf = load_scene(path)
    scene = sf.scene
    anim = scene.animation(None)
    target = parse_target(scene, meta["target"])
    keys, ok = warp_knots(scene, anim, target)
    desired = np.asarray(meta["desired_times"], dtype=np.float64)
    if not np.all(ok) or keys.shape != desired.shape:
        raise StudyError(f"{js}: {desired.shape[0]} desired times for {keys.shape[0]} keys ({int(ok.sum())} free)")
    if np.any(np.diff(desired) <= 0):
        raise StudyError(f"{js}: desired_times must increase")
    return StudyScene(name, meta.get("title", name), path, scene, anim, target, meta["target"], meta["view"],
                      tuple(meta.get("viewport", (1280, 720))), keys, desired, meta)


def load_study_scenes(names: tuple[str, ...] | list[str] | None = None, root: Path | None = None) -> list[StudyScene]:
    """The study's scenes (all four, in the paper's order, by default)."""
    return [load_study_scene(n, root) for n in (names or STUDY_SCENES)]


# --------------------------------------------------------------------------- subjects
@dataclass(frozen=True)
class Subject:
    """A simulated study subject.

    Attributes
    ----------
    index : int
        1-based number in the population.
    seed : int
        Seed of the subject's takes.
    sloppiness : float
        0 (the careful preset) .. 1 (the sloppy preset).
    params : PerformerParams
        How this subject's hand and timing behave.
    tempo_scale : float
        The subject's remembered tempo: they mean to pass key ``i`` at
        ``desired[0] + tempo_scale * (desired[i] - desired[0])`` (1 = exact).
    """

    index: int
    seed: int
    sloppiness: float
    params: PerformerParams
    tempo_scale: float

    @property
    def name(self) -> str:
        return f"S{self.index:02d}"


def subject_params(sloppiness: float, rng: np.random.Generator | None = None, spread: float = 0.15) -> PerformerParams:
    """Performer parameters between the careful (0) and sloppy (1) presets.

    Each parameter of :data:`VARYING` is interpolated geometrically
    (``careful^(1-s) * sloppy^s``; linearly where one end is 0), then
    multiplied by an individual factor ``exp(spread * N(0, 1))`` when ``rng``
    is given (people are not all on one line).

    Parameters
    ----------
    sloppiness : float
        0..1.
    rng : numpy.random.Generator, optional
    spread : float
        Log-standard deviation of the individual factors.

    Returns
    -------
    PerformerParams
    """
    s = float(sloppiness)
    if not 0.0 <= s <= 1.0:
        raise StudyError(f"sloppiness={sloppiness!r}: expected 0..1 (careful .. sloppy)")
    vals: dict[str, float] = {}
    for name in VARYING:
        a, b = float(getattr(CAREFUL, name)), float(getattr(SLOPPY, name))
        v = a ** (1 - s) * b ** s if a > 0 and b > 0 else a + (b - a) * s
        if rng is not None:
            v *= float(np.exp(spread * rng.standard_normal()))
        vals[name] = v
    vals["time_jitter"] = min(vals["time_jitter"], 0.3)
    return replace(CAREFUL, **vals)


def draw_subjects(n: int, seed: int = 0, *, tempo_spread: tuple[float, float] = (0.03, 0.08)) -> list[Subject]:
    """A seeded population of ``n`` subjects from careful to sloppy.

    Sloppiness is ``Beta(2, 2)`` (most subjects in between, a few at either
    end); the remembered tempo is ``exp(sigma * N(0, 1))`` with ``sigma``
    growing from ``tempo_spread[0]`` (careful) to ``tempo_spread[1]`` (sloppy).

    Parameters
    ----------
    n : int
        Subjects, >= 1.
    seed : int
        The same seed gives the same subjects.

    Returns
    -------
    list of Subject
    """
    if int(n) != n or n < 1:
        raise StudyError(f"subjects={n!r}: expected a whole number >= 1")
    rng = np.random.default_rng([int(seed), 0x57D7])
    out = []
    for i in range(int(n)):
        s = float(rng.beta(2.0, 2.0))
        params = subject_params(s, rng)
        sigma = tempo_spread[0] + (tempo_spread[1] - tempo_spread[0]) * s
        tempo = float(np.exp(sigma * rng.standard_normal()))
        out.append(Subject(i + 1, int(rng.integers(0, 2**31 - 1)), s, params, tempo))
    return out


# --------------------------------------------------------------------------- takes
@dataclass
class StudyTake:
    """A subject's take of a scene, as the device delivered it.

    Attributes
    ----------
    t : ndarray, shape (n,)
        Sample times, s (the device's clock).
    xy : ndarray, shape (n, 2)
        Positions, viewport pixels.
    truth : ndarray, shape (k,)
        When the subject passed each key (performer model truth), s, clock of ``performed.t``.
    intended : ndarray, shape (k,)
        The timing the subject meant (desired, under their tempo bias), s.
    device : str
    performed : PerformedTake
        The performer's exact take before the device.
    """

    t: np.ndarray
    xy: np.ndarray
    truth: np.ndarray
    intended: np.ndarray
    device: str
    performed: PerformedTake


def _take_seed(subject: Subject, scene: str) -> int:
    return int((subject.seed + zlib.crc32(scene.encode())) % (2**31 - 1))


def perform_scene(subject: Subject, sc: StudyScene, device: str = "sim", rate: float | None = None) -> StudyTake:
    """``subject`` performs ``sc`` in its view, through ``device`` (see the module docstring).

    Parameters
    ----------
    subject : Subject
    sc : StudyScene
    device : str
        One of :data:`DEVICES`.
    rate : float, optional
        The performer's sample rate, Hz (default 200, a mouse 125; the wand's camera is 30 frames/s regardless).

    Returns
    -------
    StudyTake
    """
    if device not in DEVICES:
        raise StudyError(f"unknown device {device!r}; expected one of {', '.join(DEVICES)}")
    m = sc.motion()
    idx = sc.key_index()
    d = sc.desired
    intended = d[0] + subject.tempo_scale * (d - d[0])
    take = perform(m.screen, idx, intended, subject.params, seed=_take_seed(subject, sc.name),
                   rate=float(rate or (125.0 if device == "mouse-sim" else 200.0)))
    if device == "sim":
        t, xy = _through_sim(take, m.screen, _take_seed(subject, sc.name))
    elif device == "mouse-sim":
        t, xy = _through_mouse(take, sc.viewport)
    elif device == "hid-sim":
        t, xy = _through_hid(take, sc.viewport)
    else:
        t, xy = _through_wand(take, sc.viewport, _take_seed(subject, sc.name))
    return StudyTake(t, xy, take.truth, intended, device, take)


def _through_sim(take: PerformedTake, path: np.ndarray, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """Stream ``take`` through the simulated device (device clock, late arrival, noise) and read it back."""
    from capture.sim.device import SimDevice

    dev = SimDevice.from_path(path, name="study", performer="careful", realtime=False, duration=0.0,
                              rate=take.rate, seed=seed % 2**31, devclock=True, drift=50.0, latency=0.002,
                              noise=0.3, batch=4096)
    dev.performed = take  # the subject's own take (the device's performer presets are careful / sloppy only)
    chunks = []
    with dev:
        while not dev.ended:
            b = dev.read()
            if b.shape[0]:
                chunks.append(b)
    s = np.concatenate(chunks)
    return _clean(s["t"], np.column_stack([s["x"], s["y"]]))


def _clean(t: np.ndarray, xy: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Finite samples with strictly increasing times (a device may repeat a stamp)."""
    ok = np.all(np.isfinite(xy), axis=1) & np.isfinite(t)
    t, xy = t[ok], xy[ok]
    keep = np.concatenate([[True], np.diff(t) > 0])
    return np.asarray(t[keep], dtype=np.float64), np.asarray(xy[keep], dtype=np.float64)


class _SimulatedHostClock:
    """A host clock that reads what it is set to (s): the application loop's simulated time."""

    def __init__(self) -> None:
        from capture.clock import HostClock

        self._real = HostClock()
        self.origin_ns = self._real.origin_ns
        self.origin_wall = self._real.origin_wall
        self.resolution = 1e-9
        self.t = 0.0

    def now(self) -> float:
        return self.t

    def from_monotonic(self, t_monotonic: float | np.ndarray) -> float | np.ndarray:
        return self._real.from_monotonic(t_monotonic)


def _through_mouse(take: PerformedTake, viewport: tuple[int, int], poll: float = 1 / 60) -> tuple[np.ndarray, np.ndarray]:
    """Feed ``take`` as pygame mouse events (whole pixels, ms stamps) to the mouse device, polled at 60 Hz."""
    import os

    os.environ.setdefault("SDL_VIDEODRIVER", "dummy")
    os.environ.setdefault("PYGAME_HIDE_SUPPORT_PROMPT", "1")
    import pygame as pg

    from capture.mouse.device import MouseDevice

    clock = _SimulatedHostClock()
    W, H = viewport
    dev = MouseDevice("mouse:?size=%dx%d" % (W, H), clock=clock, size=(W, H))  # type: ignore[arg-type]
    t0 = take.t - take.t[0]
    ticks = np.floor(t0 * 1000.0 + 5000.0)  # SDL ticks: ms since SDL started (here 5 s before the take)
    px = np.rint(take.xy).astype(int)
    out = []
    with dev:
        for start in np.arange(0.0, t0[-1] + poll, poll):
            sel = (t0 >= start) & (t0 < start + poll)
            events = [pg.event.Event(pg.MOUSEMOTION, pos=(int(x), int(y)), rel=(0, 0), buttons=(1, 0, 0),
                                     timestamp=int(k)) for (x, y), k in zip(px[sel], ticks[sel])]
            clock.t = start + poll + 0.001  # the loop polls at the end of the frame, a little late
            if events:
                b = dev.feed(events)
                if b.shape[0]:
                    out.append(b)
    s = np.concatenate(out)
    return _clean(s["t"] + take.t[0], np.column_stack([s["x"], s["y"]]))


def _through_hid(take: PerformedTake, viewport: tuple[int, int]) -> tuple[np.ndarray, np.ndarray]:
    """Encode ``take`` as report bytes of a simulated tablet and decode them with the pen parser."""
    from capture.hid.pen import PenDecoder
    from capture.hid.sim import PenTrajectory, builtin_tablet, encode_trajectory

    _, _, lay = builtin_tablet("xppen-deco-l", realtime=False)
    wmm, hmm = float(lay.width or 254.0), float(lay.height or 152.4)
    W, H = viewport
    scale = 0.9 * min(wmm / W, hmm / H)  # the view mapped onto 90 % of the active area, aspect kept
    ox, oy = (wmm - scale * W) / 2, (hmm - scale * H) / 2
    n = take.t.shape[0]
    x = ox + scale * take.xy[:, 0]
    y = oy + scale * take.xy[:, 1]
    ones = np.ones(n, dtype=bool)
    zeros = np.zeros(n, dtype=bool)
    traj = PenTrajectory(take.t - take.t[0], x, y, np.full(n, 0.6), np.zeros(n), np.zeros(n), ones, ones, zeros,
                         zeros, zeros)
    reports = encode_trajectory(lay, traj)
    s = PenDecoder([lay], allow_padding=True).decode(reports, traj.t, strict=False)
    xy = np.column_stack([(s["x"] - ox) / scale, (s["y"] - oy) / scale])
    return _clean(s["t"] + take.t[0], xy)


def _through_wand(take: PerformedTake, viewport: tuple[int, int], seed: int) -> tuple[np.ndarray, np.ndarray]:
    """Render a ball following ``take`` to a simulated webcam at 30 frames/s and track it."""
    from capture.wand.sim import Trajectory, WandScene, default_camera
    from capture.wand.tracking import BlobTracker

    cam = default_camera((320, 240))  # a small webcam image: a quarter of the pixels to render and search
    W, H = viewport
    depth = 0.6
    width_m = 0.42  # the view spans 42 cm at 60 cm: inside the 62-degree camera's field
    s = width_m / W
    pos = np.column_stack([(take.xy[:, 0] - W / 2) * s, (take.xy[:, 1] - H / 2) * s, np.full(take.t.shape[0], depth)])
    t0 = take.t - take.t[0]
    fps = 30.0
    nf = int(np.floor(t0[-1] * fps)) + 1
    scene = WandScene(camera=cam, marker="ball", size=0.025, trajectory=Trajectory.from_samples(t0, pos), fps=fps,
                      n_frames=nf, emissive=True, color=(255.0, 255.0, 255.0), noise=1.5, ss=1, seed=seed % 1000)
    tracker = BlobTracker("bright", camera=cam, size=0.025)
    ts, xs = [], []
    for i in range(nf):
        ob = tracker.track(scene.render(i))
        if ob.found and np.all(np.isfinite(ob.xyz)):
            p = ob.xyz
            # back onto the plane the take was drawn on, then to the view's pixels
            ts.append(scene.time(i))
            xs.append([p[0] / p[2] * depth / s + W / 2, p[1] / p[2] * depth / s + H / 2])
    if len(ts) < 2:
        raise StudyError("wand-sim: the tracker found the ball in fewer than two frames")
    return _clean(np.asarray(ts) + take.t[0], np.asarray(xs))


# --------------------------------------------------------------------------- retiming
def retime_take(sc: StudyScene, t: np.ndarray, xy: np.ndarray, method: str) -> np.ndarray:
    """Retime ``sc`` to a take with one correspondence method; the new key times, s, shape (k,).

    Times are on the take's clock less its first sample (any origin: the
    paper's error aligns the first keys).

    Raises
    ------
    RetimeError
        The method could not retime the take.
    """
    from retime.retime import RetimeOptions, retime_animation
    from retime.performance import Performance

    res = retime_animation(sc.scene, sc.animation, sc.target, Performance(np.asarray(t), np.asarray(xy)),
                           RetimeOptions(method=method), view_factory=sc.view_factory(), measure=False, motion=sc.motion())
    return np.asarray(res.warp(sc.initial), dtype=np.float64) - res.offset
