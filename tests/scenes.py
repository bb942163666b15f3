"""Random and hand-made scenes for the retiming tests (no files, no hardware)."""

from __future__ import annotations

import numpy as np

from retime.curves import Curve, Interp, TangentMode
from retime.scene import Animation, Channel, Node, Scene, Target, axis_angle_quat


def random_times(rng: np.random.Generator, n: int, t0: float = 0.0, span: float = 2.0) -> np.ndarray:
    gaps = rng.uniform(0.2, 1.0, n - 1)
    t = np.concatenate([[0.0], np.cumsum(gaps)])
    return t0 + t / t[-1] * span


def random_curve(rng: np.random.Generator, times: np.ndarray, dim: int, style: str, kind: str = "vector",
                 scale: float = 1.0) -> Curve:
    """A curve of one style: step, linear, auto, hermite, bezier2d, mixed."""
    n = times.shape[0]
    if kind == "quaternion":
        axis = rng.normal(size=3)
        vals = axis_angle_quat(axis, rng.uniform(-2.5, 2.5, n))
    else:
        vals = rng.normal(size=(n, dim)) * scale
    if style == "step":
        return Curve.from_keys(times, vals, Interp.STEP, kind=kind)
    if style == "linear":
        return Curve.from_keys(times, vals, Interp.LINEAR, kind=kind)
    if style == "auto":
        return Curve.from_keys(times, vals, Interp.BEZIER, kind=kind)
    if style == "hermite":
        return Curve.from_hermite(times, vals, rng.normal(size=vals.shape), rng.normal(size=vals.shape), kind=kind)
    if style in ("bezier2d", "mixed"):
        h = np.diff(times)
        out_dt = np.zeros(n)
        in_dt = np.zeros(n)
        fa = rng.uniform(0.05, 0.6, n - 1)
        fb = rng.uniform(0.05, 0.95 - fa)
        out_dt[:-1] = fa * h
        in_dt[1:] = -fb * h
        interp = np.full(n, Interp.BEZIER)
        if style == "mixed":
            interp = rng.choice([Interp.STEP, Interp.LINEAR, Interp.BEZIER], size=n)
        joined = rng.random(n) < 0.5
        return Curve(times=times, values=vals, interp=interp, in_dt=in_dt,
                     in_dv=rng.normal(size=vals.shape) * 0.5 * scale, out_dt=out_dt,
                     out_dv=rng.normal(size=vals.shape) * 0.5 * scale, mode=TangentMode.FIXED,
                     joined=joined, kind=kind)
    raise ValueError(style)


STYLES = ("step", "linear", "auto", "hermite", "bezier2d", "mixed")


def random_scene(rng: np.random.Generator, style: str, *, hierarchy: bool, off_centre: bool,
                 shared_times: bool) -> tuple[Scene, Target]:
    """A parent (translation + rotation) and, optionally, a child (translation + rotation + scale)."""
    n = int(rng.integers(3, 8))
    base = random_times(rng, n)

    def times():
        if shared_times:
            return base
        m = int(rng.integers(2, 8))
        return random_times(rng, m, 0.0, 2.0)

    nodes = [Node("Parent", translation=rng.normal(size=3))]
    chans = [
        Channel(0, "translation", random_curve(rng, times(), 3, style, scale=2.0)),
        Channel(0, "rotation", random_curve(rng, times(), 4, style, kind="quaternion")),
    ]
    target_node = 0
    if hierarchy:
        nodes.append(Node("Child", parent=0, translation=[1.0, 0.5, 0.0]))
        chans.append(Channel(1, "translation", random_curve(rng, times(), 3, style, scale=0.5)))
        chans.append(Channel(1, "rotation", random_curve(rng, times(), 4, style, kind="quaternion")))
        st = times()
        chans.append(Channel(1, "scale", Curve.from_keys(st, 1.0 + 0.3 * rng.random((st.shape[0], 3)), Interp.LINEAR)))
        target_node = 1
    offset = rng.normal(size=3) * 0.7 if off_centre else np.zeros(3)
    scene = Scene(nodes=nodes, animations=[Animation("anim", chans)])
    return scene, Target(target_node, offset)


def bouncing_ball(n_bounces: int = 5, spacing: float = 0.5) -> tuple[Scene, Target]:
    """A ball keyed at every apex and contact, evenly spaced in time."""
    heights = [2.0]
    h = 2.0
    for _ in range(n_bounces):
        h *= 0.7
        heights += [0.0, h]
    n = len(heights)
    t = np.arange(n) * spacing
    vals = np.column_stack([np.linspace(-3, 3, n), np.array(heights) + 0.25, np.zeros(n)])
    c = Curve.from_keys(t, vals, Interp.BEZIER)
    return Scene(nodes=[Node("Ball")], animations=[Animation("bounce", [Channel(0, "translation", c)])]), Target(0)


def traced_exactly(seed: int, style: str, *, hierarchy: bool, shared_times: bool, width: int = 1280,
                   height: int = 720):
    """A random scene (:func:`random_scene`, off centre) and a take that is its projected path played at a timing.

    The timing is a random monotone warp with knots where the channels allow, sampled at 1 kHz; the take is
    drawn in the front view, framed on the path.  Returns ``(scene, animation, target, T, xy, view, true)``:
    the take's times (n,), seconds, and positions (n, 2), pixels, the view, and the true warp (old time to
    the take's time, :class:`retime.warp.TimeWarp`).
    """
    from dataclasses import replace

    from retime.camera import make_view
    from retime.paths import motion_path
    from retime.retime import knot_mask
    from retime.warp import TimeWarp

    rng = np.random.default_rng(seed)
    scene, target = random_scene(rng, style, hierarchy=hierarchy, off_centre=True, shared_times=shared_times)
    anim = scene.animations[0]
    keys = np.unique(np.concatenate([c.curve.times for c in scene.target_channels(target, anim)]))
    knots = keys[knot_mask(keys, scene.driving_channels(target, anim))]
    new = np.concatenate([[0.0], np.cumsum(rng.uniform(0.3, 3.0, knots.shape[0] - 1))])
    new = new / new[-1] * rng.uniform(1.0, 4.0)
    true = TimeWarp(knots, new + knots[0])
    performed = Animation("performed", [replace(c, curve=c.curve.retimed(true(c.curve.times))[0])
                                        for c in anim.channels])
    T = np.append(np.arange(true.new[0], true.new[-1], 1e-3), true.new[-1])
    view = motion_path(scene, anim, target, lambda w: make_view(scene, "front", w, width, height), 800).view
    xy = view.project(scene.world_points(target, T, performed))
    return scene, anim, target, T, xy, view, true
