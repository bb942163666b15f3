"""Accuracy of every correspondence method over a generated suite of performances.

Run::

    python benchmarks/bench_correspondence_accuracy.py            # the full suite
    python benchmarks/bench_correspondence_accuracy.py --quick    # one seed per case

Each case is a keyframed shape (wave, circle arc, spiral, loops, zigzag,
bouncing ball, a 3-D path seen in perspective) with a known performed
timing: the animation retimed by a random monotone warp, projected,
sampled at 200 Hz, then spoilt by a condition:

``clean``       the projected path itself;
``similarity``  rotated up to ±45°, scaled 0.5–2×, shifted;
``overshoot``   5–8 % of the path's length traced before its start and after its end;
``noisy``       a slow wobble (±1.5 % of the path's size) and sample jitter;
``all``         all of the above at once.

Metric: for every key, ``|new time − true time|`` as a percentage of the
take's duration, after the full retiming pipeline.  The table gives the
median and the 90th percentile per method, over all keys of all cases, and
per condition.  The generator is also used by ``tests/test_correspondence_*.py``.
"""

from __future__ import annotations

import argparse
import sys
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

if __name__ == "__main__":  # runnable from anywhere in the checkout
    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from retime.camera import View, make_view  # noqa: E402
from retime.curves import Curve, Interp  # noqa: E402
from retime.scene import Animation, Channel, Node, Scene, Target  # noqa: E402

W, H = 1280, 720
SHAPES = ("wave", "circle_arc", "spiral", "loops", "zigzag", "bounce", "perspective3d")
CONDITIONS = ("clean", "similarity", "overshoot", "noisy", "all")


def shape_keys(name: str) -> tuple[np.ndarray, int]:
    """World key positions (k, 3) of a shape and its interpolation."""
    if name == "wave":
        x = np.linspace(-4, 4, 9)
        y = np.where(np.arange(9) % 2 == 0, -1.0, 1.0) * np.linspace(1.0, 1.6, 9)
        return np.column_stack([x, y, 0 * x]), Interp.BEZIER
    if name == "circle_arc":
        a = np.deg2rad(np.arange(0, 271, 30.0)) - np.pi / 2
        return np.column_stack([2 * np.cos(a), 2 * np.sin(a), 0 * a]), Interp.BEZIER
    if name == "spiral":
        a = np.deg2rad(np.arange(0, 2 * 360 + 1, 45.0))
        r = 0.5 + 2.0 * a / a[-1]
        return np.column_stack([r * np.cos(a), r * np.sin(a), 0 * a]), Interp.BEZIER
    if name == "loops":
        u = np.linspace(0, 3 * 2 * np.pi, 19)
        return np.column_stack([0.35 * u - 1.1 * np.sin(u), -1.1 * np.cos(u), 0 * u]), Interp.BEZIER
    if name == "zigzag":
        x = np.linspace(-4, 4, 8)
        y = np.where(np.arange(8) % 2 == 0, 0.0, 2.0)
        return np.column_stack([x, y, 0 * x]), Interp.LINEAR
    if name == "bounce":
        h, heights = 2.0, [2.0]
        for _ in range(4):
            h *= 0.7
            heights += [0.0, h]
        n = len(heights)
        return np.column_stack([np.linspace(-3, 3, n), np.array(heights), np.zeros(n)]), Interp.BEZIER
    if name == "perspective3d":
        a = np.linspace(0, 1.5 * 2 * np.pi, 13)
        return np.column_stack([1.8 * np.cos(a), 0.5 * a - 2.0, 1.8 * np.sin(a)]), Interp.BEZIER
    raise ValueError(name)


def perspective_view(world: np.ndarray) -> View:
    """A perspective camera above and in front of the path, looking at its centre."""
    centre = (world.min(0) + world.max(0)) / 2
    eye = centre + np.array([0.0, 3.0, 9.0])
    f = centre - eye
    f /= np.linalg.norm(f)
    r = np.cross(f, [0.0, 1.0, 0.0])
    r /= np.linalg.norm(r)
    up = np.cross(r, f)
    R = np.vstack([r, up, -f])
    M = np.eye(4)
    M[:3, :3] = R
    M[:3, 3] = -R @ eye
    return View("persp", "perspective", M, W, H, 900.0, 900.0, W / 2, H / 2, 0.1)


@dataclass
class Case:
    """One generated performance with its truth."""

    shape: str
    condition: str
    seed: int
    scene: Scene
    target: Target
    view: View
    t: np.ndarray  # take sample times, s, from 0
    xy: np.ndarray  # (n, 2) px
    key_old: np.ndarray  # old key times
    key_true: np.ndarray  # true key times in the take, s from its first sample
    duration: float


def make_case(shape: str, condition: str, seed: int, rate: float = 200.0) -> Case:
    """Build one case of the suite (deterministic in its arguments)."""
    rng = np.random.default_rng([SHAPES.index(shape), CONDITIONS.index(condition), seed])
    P, interp = shape_keys(shape)
    k = P.shape[0]
    old = np.concatenate([[0.0], np.cumsum(rng.uniform(0.6, 1.4, k - 1))])
    old = old / old[-1] * 3.0
    curve = Curve.from_keys(old, P, interp)
    scene = Scene(nodes=[Node("Target")], animations=[Animation("anim", [Channel(0, "translation", curve)])])
    target = Target(0)
    new = np.concatenate([[0.0], np.cumsum(rng.uniform(0.35, 2.5, k - 1))])
    new = new / new[-1] * rng.uniform(2.0, 4.0)
    perf_curve = curve.retimed(new)[0]
    perf = Animation("perf", [Channel(0, "translation", perf_curve)])
    ts = np.linspace(0, 3.0, 800)
    world = scene.world_points(target, ts, scene.animations[0])
    view = perspective_view(world) if shape == "perspective3d" else make_view(scene, "front", world, W, H)
    T = np.arange(0.0, new[-1], 1.0 / rate)
    T = np.append(T, new[-1])
    xy = view.project(scene.world_points(target, T, perf))
    L = float(np.sum(np.linalg.norm(np.diff(xy, axis=0), axis=1)))
    size = float(np.linalg.norm(np.ptp(xy, axis=0)))
    pre = 0.0
    if condition in ("overshoot", "all"):
        out = []
        for end in (0, 1):
            frac = rng.uniform(0.05, 0.08)
            seg = xy[-8:] if end else xy[:8]
            d = seg[-1] - seg[0] if end else seg[0] - seg[-1]
            d /= max(np.linalg.norm(d), 1e-12)
            dur = frac * new[-1]
            tt = np.arange(1, int(round(dur * rate)) + 1) / rate
            pts = (xy[-1] if end else xy[0]) + d * (frac * L * tt / dur)[:, None]
            out.append((tt, pts))
        (t0, p0), (t1, p1) = out
        pre = float(t0[-1])
        T = np.concatenate([-t0[::-1], T, T[-1] + t1])
        xy = np.vstack([p0[::-1], xy, p1])
    if condition in ("noisy", "all"):
        arc = np.concatenate([[0], np.cumsum(np.linalg.norm(np.diff(xy, axis=0), axis=1))])
        tang = np.gradient(xy, axis=0)
        nrm = np.column_stack([-tang[:, 1], tang[:, 0]])
        nrm /= np.maximum(np.linalg.norm(nrm, axis=1, keepdims=True), 1e-12)
        cyc = rng.uniform(3, 6)
        wob = 0.015 * size * np.sin(2 * np.pi * cyc * arc / arc[-1] + rng.uniform(0, 2 * np.pi))
        xy = xy + nrm * wob[:, None] + rng.normal(0, 0.0015 * size, xy.shape)
    if condition in ("similarity", "all"):
        ang = np.deg2rad(rng.uniform(-45, 45))
        sc = float(np.exp(rng.uniform(np.log(0.5), np.log(2.0))))
        c = xy.mean(axis=0)
        R = np.array([[np.cos(ang), -np.sin(ang)], [np.sin(ang), np.cos(ang)]])
        xy = (xy - c) @ R.T * sc + c + rng.uniform(-80, 80, 2)
    T = T - T[0]
    return Case(shape, condition, seed, scene, target, view, T, xy, old, new + pre, float(T[-1]))


def key_errors(case: Case, method: str, samples: int = 2000) -> np.ndarray:
    """Per-key |error| as % of the take's duration after retiming ``case`` with ``method``."""
    from retime.retime import RetimeOptions, retime_animation
    from retime.performance import Performance

    res = retime_animation(case.scene, case.scene.animations[0], case.target, Performance(case.t, case.xy),
                           RetimeOptions(method=method, samples=samples), view_factory=lambda w: case.view,
                           measure=False)
    new = np.array([k.new for k in res.keys]) - res.offset
    return np.abs(new - case.key_true) / case.duration * 100.0


def suite(seeds: int = 3) -> list[tuple[str, str, int]]:
    return [(s, c, k) for s in SHAPES for c in CONDITIONS for k in range(seeds)]


def main(argv: list[str] | None = None) -> int:
    from retime.correspondence import METHODS

    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--quick", action="store_true", help="one seed per case instead of three")
    ap.add_argument("--seeds", type=int, default=None)
    ap.add_argument("--methods", default=",".join(METHODS))
    ap.add_argument("--by-shape", action="store_true", help="also print a table per shape")
    args = ap.parse_args(argv)
    seeds = args.seeds or (1 if args.quick else 3)
    methods = args.methods.split(",")
    cases = [make_case(*c) for c in suite(seeds)]
    errs: dict[str, dict[tuple[str, str], list[np.ndarray]]] = {m: {} for m in methods}
    secs = {m: 0.0 for m in methods}
    failures = {m: 0 for m in methods}
    for case in cases:
        for m in methods:
            t0 = time.perf_counter()
            try:
                e = key_errors(case, m)
            except Exception as exc:  # a method that fails outright scores 100 % on every key
                failures[m] += 1
                e = np.full(case.key_old.shape, 100.0)
                print(f"  {m} failed on {case.shape}/{case.condition}/{case.seed}: {exc}", file=sys.stderr)
            secs[m] += time.perf_counter() - t0
            errs[m].setdefault((case.shape, case.condition), []).append(e)

    def stats(m, pred):
        v = np.concatenate([e for (s, c), es in errs[m].items() if pred(s, c) for e in es])
        return np.median(v), np.percentile(v, 90)

    print(f"keyframe time error, % of the take's duration: median / p90 over every key "
          f"({len(cases)} cases, {len(SHAPES)} shapes x {len(CONDITIONS)} conditions x {seeds} seed(s))\n")
    cols = ["all cases"] + list(CONDITIONS)
    w = 16
    print(f"{'method':<10}" + "".join(f"{c:>{w}}" for c in cols) + f"{'s/case':>9}{'failed':>8}")
    for m in methods:
        row = [stats(m, lambda s, c: True)] + [stats(m, lambda s, c, cc=cc: c == cc) for cc in CONDITIONS]
        print(f"{m:<10}" + "".join(f"{a:>7.2f} /{b:>7.2f}" for a, b in row)
              + f"{secs[m] / len(cases):>9.3f}{failures[m]:>8}")
    if args.by_shape:
        print("\nper shape, all conditions (median / p90):\n")
        print(f"{'method':<10}" + "".join(f"{s:>{w}}" for s in SHAPES))
        for m in methods:
            print(f"{m:<10}" + "".join("{:>7.2f} /{:>7.2f}".format(*stats(m, lambda s, c, ss=ss: s == ss))
                                       for ss in SHAPES))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
