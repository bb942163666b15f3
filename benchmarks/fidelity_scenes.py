"""Scenes and performed takes for ``bench_fidelity.py`` (importable from tests).

Every scene is built with retime's own classes (:class:`~retime.scene.Scene`,
:class:`~retime.scene.Animation`, :class:`~retime.scene.Channel`,
:class:`~retime.curves.Curve`) or loaded with retime's loaders, and every take
comes from the human performer model (:mod:`capture.performer`), so each
take's truth (when the performer passed every key) is exact.

Scene classes (:data:`CLASSES`):

``bundled``     recordings/bounce/bounce.gltf, recordings/foreign/pendulum.gltf,
                recordings/examples/two-keys.perftime.json
``turnaround``  out-and-back paths whose turning keys have zero tangents
                (CUBICSPLINE with zero slopes, Bezier with flat handles)
``hold``        an ease into a final hold; a hold in the middle (two keys at one place)
``bounce400``   a ball bouncing 200 times in one front view: 401 keys
``baked1000``   a curve baked with a key on every frame: 1,000 keys
``pendulum``    swings back and forth over the same arc (a rotating parent)
``loops``       looping curves and a spiral
``letters``     cursive strokes: a curly brace (cusp), an "m" (retraced humps), "ell" loops

:func:`make_take` turns a scene into a case: the motion path in the scene's
view (1280x720), the desired new timing (the old key times under a random
smooth monotone warp) and a :class:`~capture.performer.PerformedTake`.
"""

from __future__ import annotations

import sys
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Callable

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:  # runnable from anywhere in the checkout
    sys.path.insert(0, str(ROOT))

from capture.performer import PerformedTake, PerformerParams, noiseless, perform, preset  # noqa: E402
from retime.camera import View, make_view  # noqa: E402
from retime.curves import Curve, Interp, TangentMode  # noqa: E402
from retime.paths import MotionPath, motion_path  # noqa: E402
from retime.retime import choose_target, warp_knots  # noqa: E402
from retime.scene import Animation, Channel, Node, Scene, Target  # noqa: E402

W, H = 1280, 720
FPS = 24.0
CLASSES = ("bundled", "turnaround", "hold", "bounce400", "baked1000", "pendulum", "loops", "letters")


@dataclass
class FidelityScene:
    """A scene to perform, with what is special about its keys.

    Attributes
    ----------
    name : str
    cls : str
        One of :data:`CLASSES`.
    scene : Scene
    animation : Animation
    target : Target
    view : str
        View spec for :func:`retime.camera.make_view`.
    turn_times : list of float
        Old times (s) of keys where the path turns back with zero tangents.
    final_hold_time : float or None
        Old time (s) of the key where the final hold starts (the arrival).
    """

    name: str
    cls: str
    scene: Scene
    animation: Animation
    target: Target
    view: str = "front"
    turn_times: list[float] = field(default_factory=list)
    final_hold_time: float | None = None

    def view_factory(self) -> Callable[[np.ndarray], View]:
        """``world path (m, 3) -> View``, as ``perftime retime`` builds it."""
        scene, anim, spec = self.scene, self.animation, self.view
        return lambda world: make_view(scene, spec, world, W, H, anim)


# --------------------------------------------------------------------------- builders
def _one_node(name: str, curve: Curve, path: str = "translation") -> tuple[Scene, Animation, Target]:
    anim = Animation("anim", [Channel(0, path, curve)])
    return Scene(nodes=[Node(name)], animations=[anim]), anim, Target(0)


def _times(rng: np.random.Generator, k: int, total: float, spread: float = 0.4) -> np.ndarray:
    """Uneven old key times from 0 to ``total`` s (a novice's timing)."""
    d = rng.uniform(1 - spread, 1 + spread, k - 1)
    return np.concatenate([[0.0], np.cumsum(d)]) / d.sum() * total


def _xyz(p2: np.ndarray) -> np.ndarray:
    p2 = np.asarray(p2, dtype=np.float64)
    return np.column_stack([p2[:, 0], p2[:, 1], np.zeros(p2.shape[0])])


def bundled_scenes() -> list[FidelityScene]:
    """The scenes shipped in recordings/, loaded as ``perftime retime`` loads them."""
    from scenefiles import load_scene

    out = []
    for rel, name in (("recordings/bounce/bounce.gltf", "bounce.gltf"),
                      ("recordings/foreign/pendulum.gltf", "pendulum.gltf"),
                      ("recordings/examples/two-keys.perftime.json", "two-keys.json")):
        sf = load_scene(ROOT / rel)
        scene = sf.scene
        anim = scene.animation(None)
        target = choose_target(scene, anim)
        turns = [1.0] if name == "pendulum.gltf" else []  # 0.6 cos(pi t): the swing turns back at t = 1 s
        out.append(FidelityScene(name, "bundled", scene, anim, target, "front", turns))
    return out


def turnaround_scenes() -> list[FidelityScene]:
    """Out-and-back paths whose turning keys have zero tangents."""
    out = []
    # one turn, CUBICSPLINE (glTF) with a zero slope at the reversal
    t = np.array([0.0, 0.8, 1.5, 2.4, 3.0])
    P = _xyz([[-3, 0], [0, 0.6], [3, 0.3], [0.2, -0.5], [-2.5, -0.2]])
    m = np.array([[4, 0.8, 0], [4, -0.1, 0], [0, 0, 0], [-4, -0.5, 0], [-4, 0.6, 0]], dtype=float)
    sc, an, tg = _one_node("Slider", Curve.from_hermite(t, P, m, m))
    out.append(FidelityScene("turn-cubicspline", "turnaround", sc, an, tg, "front", [1.5]))
    # a shuttle: every key a stop (Blender's auto-clamped extremes), drifting up
    k = 7
    t = np.linspace(0.0, 4.2, k)
    x = np.where(np.arange(k) % 2 == 0, -3.0, 3.0)
    P = _xyz(np.column_stack([x, np.linspace(0, 1.5, k) + 0.3 * np.sin(np.arange(k))]))
    z = np.zeros((k, 3))
    sc, an, tg = _one_node("Shuttle", Curve.from_hermite(t, P, z, z))
    out.append(FidelityScene("turn-shuttle", "turnaround", sc, an, tg, "front", list(t[1:-1])))
    # Bezier with flat (FIXED) handles at the turns and auto handles between them
    pts = np.array([[-3, 0], [-1, 0.8], [2.5, 1.0], [0.5, 0.2], [-2.5, -0.3], [-0.5, -1.0], [3, -0.8]], dtype=float)
    t = np.array([0.0, 0.6, 1.3, 1.9, 2.6, 3.1, 3.8])
    mode = np.full(7, TangentMode.AUTO)
    mode[[2, 4]] = TangentMode.FIXED
    c = Curve.from_keys(t, _xyz(pts), Interp.BEZIER, mode=mode)
    sc, an, tg = _one_node("Wiper", c)
    out.append(FidelityScene("turn-bezier-flat", "turnaround", sc, an, tg, "front", [1.3, 2.6]))
    # a zero tangent at a sharp corner (about 120 degrees of turn), not a full reversal
    pts = np.array([[-3, -1], [-1, -0.2], [1, 0.6], [-0.2, 1.6], [-1.4, 2.4]], dtype=float)
    t = np.array([0.0, 0.7, 1.4, 2.0, 2.8])
    mode = np.full(5, TangentMode.AUTO)
    mode[2] = TangentMode.FIXED
    sc, an, tg = _one_node("Corner", Curve.from_keys(t, _xyz(pts), Interp.BEZIER, mode=mode))
    out.append(FidelityScene("turn-corner", "turnaround", sc, an, tg, "front", [1.4]))
    return out


def hold_scenes() -> list[FidelityScene]:
    """An ease into a final hold, and a hold in the middle (two keys at one place)."""
    out = []
    pts = np.array([[-3, -1], [-1.5, 0.5], [0, 1.0], [1.5, 0.4], [2.6, -0.3], [3, -0.5], [3, -0.5]], dtype=float)
    t = np.array([0.0, 0.5, 1.1, 1.6, 2.1, 2.8, 3.8])
    mode = np.full(7, TangentMode.AUTO)
    mode[[5, 6]] = TangentMode.FIXED  # flat handles: an ease into the rest, then the rest
    sc, an, tg = _one_node("Head", Curve.from_keys(t, _xyz(pts), Interp.BEZIER, mode=mode))
    out.append(FidelityScene("ease-final-hold", "hold", sc, an, tg, "front", [], final_hold_time=2.8))
    # per-component F-curves (as Blender exports), many keys, ease into a final hold
    k = 40
    t = np.linspace(0, 5.0, k)
    ease = np.concatenate([np.linspace(0, 0.9, k - 6), 0.9 + 0.1 * np.sin(np.linspace(0, np.pi / 2, 7)[1:])])
    base = np.column_stack([3 * np.cos(2.5 * ease) - 1.5, 1.5 * np.sin(3.5 * ease), 0.2 * ease])
    base[-1] = base[-2]  # the last two keys at one place: a final hold
    chans = []
    for comp in range(3):
        mode = np.full(k, TangentMode.AUTO)
        mode[-2:] = TangentMode.FIXED
        chans.append(Channel(0, "translation", Curve.from_keys(t, base[:, comp], Interp.BEZIER, mode=mode),
                             component=comp))
    an = Animation("anim", chans)
    sc = Scene(nodes=[Node("Head")], animations=[an])
    out.append(FidelityScene("head-fcurves-final-hold", "hold", sc, an, Target(0), "front", [],
                             final_hold_time=float(t[-2])))
    # a hold in the middle
    pts = np.array([[-3, 0], [-1.5, 1.0], [0, 0.2], [0, 0.2], [1.5, -0.8], [3, 0.3]], dtype=float)
    t = np.array([0.0, 0.6, 1.2, 2.0, 2.6, 3.2])
    mode = np.full(6, TangentMode.AUTO)
    mode[[2, 3]] = TangentMode.FIXED
    sc, an, tg = _one_node("Waiter", Curve.from_keys(t, _xyz(pts), Interp.BEZIER, mode=mode))
    out.append(FidelityScene("mid-hold", "hold", sc, an, tg, "front", []))
    return out


def bounce400_scene(bounces: int = 200, seed: int = 4) -> FidelityScene:
    """A ball bouncing ``bounces`` times in one front view: apex and contact keys, 0.5 s apart."""
    rng = np.random.default_rng(seed)
    k = 2 * bounces + 1
    t = np.arange(k) * 0.5
    width = 3.5 / bounces  # one bounce's width: the whole run fills a 16:9 view
    x = np.arange(k) * width / 2
    hts = rng.uniform(1.4, 2.0, bounces + 1)
    y = np.where(np.arange(k) % 2 == 0, hts[np.arange(k) // 2], 0.0)
    vy = 2 * 2.0 / 0.5  # fall speed at a contact, units/s (broken tangents: a V at the ground)
    vx = width / 2 / 0.5
    a = np.zeros((k, 3))
    b = np.zeros((k, 3))
    a[:, 0] = b[:, 0] = vx
    contact = np.arange(k) % 2 == 1
    a[contact, 1] = -vy
    b[contact, 1] = vy
    P = np.column_stack([x, y, np.zeros(k)])
    sc, an, tg = _one_node("Ball", Curve.from_hermite(t, P, a, b))
    return FidelityScene(f"bounce-{k - 1}keys", "bounce400", sc, an, tg, "front", [])


def baked1000_scene(keys: int = 1000) -> FidelityScene:
    """A wandering, looping curve baked with a LINEAR key on every frame @24 fps."""
    t = np.arange(keys) / FPS
    x = 3 * np.sin(2 * np.pi * t / 20.0) + 0.6 * np.sin(2 * np.pi * t / 3.1)
    y = 2 * np.sin(2 * np.pi * t / 13.0 + 1.0) + 0.5 * np.cos(2 * np.pi * t / 2.3)
    sc, an, tg = _one_node("Baked", Curve.from_keys(t, _xyz(np.column_stack([x, y])), Interp.LINEAR))
    return FidelityScene(f"baked-{keys}keys", "baked1000", sc, an, tg, "front", [])


def _pendulum(name: str, amplitudes: np.ndarray, half_period: float = 0.9) -> FidelityScene:
    """A bob on a rotating pivot swinging between +-amplitude (rad); keys at the ends and the bottom."""
    swings = amplitudes.shape[0]
    k = 2 * swings + 1
    t = np.arange(k) * half_period / 2
    # angle(t): A_j cos(pi t / T) within swing j, keys at extremes (zero speed) and at the bottom
    th = np.zeros(k)
    dth = np.zeros(k)
    for i in range(k):
        j = min(i // 2, swings - 1)
        A = amplitudes[j]
        ph = np.pi * t[i] / half_period
        th[i] = A * np.cos(ph)
        dth[i] = -A * np.pi / half_period * np.sin(ph)
    th[np.arange(k) % 2 == 1] = 0.0
    q = np.column_stack([np.zeros(k), np.zeros(k), np.sin(th / 2), np.cos(th / 2)])
    dq = np.column_stack([np.zeros(k), np.zeros(k), 0.5 * np.cos(th / 2) * dth, -0.5 * np.sin(th / 2) * dth])
    curve = Curve.from_hermite(t, q, dq, dq, kind="quaternion")
    pivot = Node("Pivot", translation=np.array([0.0, 2.0, 0.0]))
    bob = Node("Bob", parent=0, translation=np.array([0.0, -1.5, 0.0]))
    an = Animation("Swing", [Channel(0, "rotation", curve)])
    sc = Scene(nodes=[pivot, bob], animations=[an])
    turns = [float(v) for v in t[2:-1:2]]
    return FidelityScene(name, "pendulum", sc, an, Target(1), "front", turns)


def pendulum_scenes() -> list[FidelityScene]:
    """Swings retracing one arc, and swings that die down (passes nearly on top of each other)."""
    return [_pendulum("pendulum-retrace", np.full(6, 0.7)),
            _pendulum("pendulum-decay", 0.8 * 0.85 ** np.arange(6))]


def loop_scenes() -> list[FidelityScene]:
    """Loops (a prolate cycloid) and a spiral, auto Bezier handles."""
    out = []
    rng = np.random.default_rng(7)
    u = np.linspace(0, 3 * 2 * np.pi, 19)
    P = _xyz(np.column_stack([0.35 * u - 1.1 * np.sin(u), -1.1 * np.cos(u)]))
    sc, an, tg = _one_node("Looper", Curve.from_keys(_times(rng, 19, 4.5), P, Interp.BEZIER))
    out.append(FidelityScene("loops", "loops", sc, an, tg))
    a = np.deg2rad(np.arange(0, 2 * 360 + 1, 45.0))
    r = 0.5 + 2.0 * a / a[-1]
    P = _xyz(np.column_stack([r * np.cos(a), r * np.sin(a)]))
    sc, an, tg = _one_node("Spiral", Curve.from_keys(_times(rng, a.shape[0], 4.0), P, Interp.BEZIER))
    out.append(FidelityScene("spiral", "loops", sc, an, tg))
    return out


def letter_scenes() -> list[FidelityScene]:
    """Cursive strokes: keys at the letter's control points; cusps as flat (FIXED) keys."""
    out = []
    rng = np.random.default_rng(9)
    letters = {
        # a curly brace in one stroke, with a cusp at its middle point
        "brace": ([[1.0, 2.0], [0.35, 1.7], [0.3, 0.6], [-0.3, 0.0], [0.3, -0.6], [0.35, -1.7], [1.0, -2.0]], [3]),
        # an "m": up, over, down to the baseline, back up the same stroke (cusps at the bottoms)
        "m": ([[0.0, 0.0], [0.05, 0.8], [0.5, 1.1], [0.95, 0.7], [1.0, 0.0], [1.05, 0.8], [1.5, 1.1],
               [1.95, 0.7], [2.0, 0.0], [2.3, 0.3]], [4, 8]),
        # "ell": loops up and back down
        "ell": ([[0.0, 0.0], [0.7, 0.5], [1.0, 1.6], [0.75, 2.1], [0.5, 1.6], [0.7, 0.4], [1.2, 0.0],
                 [1.9, 0.5], [2.2, 1.6], [1.95, 2.1], [1.7, 1.6], [1.9, 0.4], [2.4, 0.0]], []),
    }
    for name, (pts, cusps) in letters.items():
        pts = np.asarray(pts, dtype=float)
        k = pts.shape[0]
        mode = np.full(k, TangentMode.AUTO)
        mode[cusps] = TangentMode.FIXED
        t = _times(rng, k, 0.35 * k)
        sc, an, tg = _one_node("Pen", Curve.from_keys(t, _xyz(pts), Interp.BEZIER, mode=mode))
        out.append(FidelityScene(f"letter-{name}", "letters", sc, an, tg, "front", [float(t[c]) for c in cusps]))
    return out


def all_scenes(classes: tuple[str, ...] = CLASSES) -> list[FidelityScene]:
    """Every scene of the given classes, in :data:`CLASSES` order."""
    makers = {
        "bundled": bundled_scenes,
        "turnaround": turnaround_scenes,
        "hold": hold_scenes,
        "bounce400": lambda: [bounce400_scene()],
        "baked1000": lambda: [baked1000_scene()],
        "pendulum": pendulum_scenes,
        "loops": loop_scenes,
        "letters": letter_scenes,
    }
    out: list[FidelityScene] = []
    for c in classes:
        if c not in makers:
            raise ValueError(f"unknown scene class {c!r}; expected one of {', '.join(CLASSES)}")
        out.extend(makers[c]())
    return out


# --------------------------------------------------------------------------- takes
@dataclass
class Case:
    """One performed take of a scene, with its truth.

    Attributes
    ----------
    fs : FidelityScene
    preset : str
        ``careful``, ``sloppy`` or ``careful-jitterfree``.
    seed : int
    motion : MotionPath
        The dense motion path the performer traced.
    knots : ndarray, shape (k,)
        Old key times that are free knots of the warp, s.
    desired : ndarray, shape (k,)
        The timing the performer meant (old times under a random smooth warp), s.
    take : PerformedTake
    """

    fs: FidelityScene
    preset: str
    seed: int
    motion: MotionPath
    knots: np.ndarray
    desired: np.ndarray
    take: PerformedTake

    @property
    def truth(self) -> np.ndarray:
        """True key times, s from the take's first sample, shape (k,)."""
        return self.take.truth - self.take.t[0]

    def retimed(self, method: str) -> np.ndarray:
        """The knots' new times (s from the take's first sample) when ``method`` retimes the scene to the take."""
        return retimed_knots(self.fs.scene, self.fs.animation, self.fs.target, self.fs.view_factory(),
                             self.take.t, self.take.xy[:, :2], self.knots, method)


def retimed_knots(scene: Scene, animation: Animation, target: Target, view_factory: Callable, t: np.ndarray,
                  xy: np.ndarray, knots: np.ndarray, method: str) -> np.ndarray:
    """``knots`` (old times, s, shape (k,)) after :func:`retime.retime.retime_animation` with ``method``, as
    times in the take (s from its first sample), for a take ``t`` (n,) s, ``xy`` (n, 2) px."""
    from retime.performance import Performance
    from retime.retime import RetimeOptions, retime_animation

    res = retime_animation(scene, animation, target, Performance(t, xy), RetimeOptions(method=method),
                           view_factory=view_factory, measure=False)
    return np.asarray(res.warp(knots), dtype=np.float64) - res.offset


def random_warp(old: np.ndarray, rng: np.random.Generator, strength: float = 0.3) -> np.ndarray:
    """Old key times (k,) under a random smooth monotone warp, from 0, s.

    The local rate is ``exp(strength * n(t))`` with ``n`` a smooth unit
    random function (correlated over a few keys or 0.8 s, whichever is
    longer), and the whole timing is scaled by 0.8-1.25.
    """
    span = float(old[-1] - old[0])
    grid = np.linspace(old[0], old[-1], max(200, 8 * old.shape[0]))
    corr = max(0.8, 3 * span / max(old.shape[0] - 1, 1))
    n_knots = int(np.clip(span / corr, 2, 2000)) + 2
    ctrl = rng.standard_normal(n_knots)
    n = np.interp(grid, np.linspace(old[0], old[-1], n_knots), ctrl)
    r = np.exp(strength * n)
    cum = np.concatenate([[0.0], np.cumsum(0.5 * (r[1:] + r[:-1]) * np.diff(grid))])
    new = np.interp(old, grid, cum)
    return new / new[-1] * span * rng.uniform(0.8, 1.25)


#: sample rate of each preset's device, Hz (a tablet's 200 Hz unless listed): the ``mouse`` preset is a USB mouse
PRESET_RATES = {"mouse": 125.0, "mouse-studio": 125.0}

#: the studio's canvas shows the 1280 x 720 viewport at this scale in a window of about 1100 x 750 (the scale is
#: under 1 in any window smaller than about 1600 x 900), so a mouse's window pixel is 1 / STUDIO_SCALE viewport px
STUDIO_SCALE = 0.7
#: the mouse in the studio (``mouse-studio``: the ``mouse`` preset on that grid of 1.43 px)
STUDIO_PRESETS = ("mouse-studio",)


#: presets of a hand without tremor (as a tablet driver's smoothing gives it): the preset, ``tremor`` 0
STEADY_PRESETS = ("careful-steady", "sloppy-steady")


def performer_params(name: str) -> PerformerParams:
    """``careful``, ``sloppy``, ``mouse``, ``careful-jitterfree`` (careful without tremor, wobble, hooks or jitter),
    or ``careful-steady`` / ``sloppy-steady`` (the preset without tremor only: :data:`STEADY_PRESETS`), or
    ``mouse-studio`` (the mouse on the studio's grid of ``1 / STUDIO_SCALE`` viewport pixels: :data:`STUDIO_PRESETS`)."""
    if name == "careful-jitterfree":
        return noiseless(preset("careful"))
    if name in STUDIO_PRESETS:
        return replace(preset("mouse"), quantum=1.0 / STUDIO_SCALE)
    if name in STEADY_PRESETS:
        return replace(preset(name.removesuffix("-steady")), tremor=0.0)
    return preset(name)


def make_take(fs: FidelityScene, preset_name: str, seed: int, rate: float | None = None) -> Case:
    """Perform ``fs`` with a preset: deterministic in (scene name, preset, seed).

    ``rate`` is the device's sample rate, Hz (default: the preset's, :data:`PRESET_RATES`, else 200).
    """
    if rate is None:
        rate = PRESET_RATES.get(preset_name, 200.0)
    key_times, knot_ok = warp_knots(fs.scene, fs.animation, fs.target)
    knots = key_times[knot_ok]
    n = int(max(4000, 40 * knots.shape[0]))
    motion = motion_path(fs.scene, fs.animation, fs.target, fs.view_factory(), n)
    idx = np.searchsorted(motion.t, knots)
    idx = np.clip(idx, 0, motion.t.shape[0] - 1)
    if not np.allclose(motion.t[idx], knots, rtol=0, atol=1e-9):
        raise RuntimeError(f"{fs.name}: key times are not samples of the motion path")
    name_seed = int.from_bytes(fs.name.encode()[:8].ljust(8, b"\0"), "little") % (2**31)
    rng = np.random.default_rng([name_seed, seed, 17])
    desired = random_warp(knots, rng)
    origin = float(rng.uniform(0.0, 50.0))
    take = perform(motion.screen, idx, desired, performer_params(preset_name), seed=seed, rate=rate, origin=origin)
    return Case(fs, preset_name, seed, motion, knots, desired, take)


__all__ = ["FidelityScene", "Case", "CLASSES", "FPS", "W", "H", "PRESET_RATES", "STEADY_PRESETS", "STUDIO_PRESETS", "STUDIO_SCALE", "all_scenes", "make_take", "random_warp",
           "performer_params", "retimed_knots", "bundled_scenes", "turnaround_scenes", "hold_scenes", "bounce400_scene",
           "baked1000_scene", "pendulum_scenes", "loop_scenes", "letter_scenes"]
