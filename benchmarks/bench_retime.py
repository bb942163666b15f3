"""Benchmark: the whole retime step (min-max correspondence unless --method says otherwise).

    python benchmarks/bench_retime.py [--repeat N] [--method minmax|auto|...] [--ease] [--large]

A ball keyed 50 times (25 bounces), a 5,000-sample motion path and a
5,000-sample performance (the path traced at another timing, with jitter).
Prints the median and 90th-percentile time of `retime_animation` and, as a
reference measured in the same run, the time numpy takes to evaluate the
same curve at 5,000 times (the least any retiming must do), and their ratio.
The interactive budget is one frame, 16 ms.  The retime step samples the
motion path anew on every run, so nothing of one run's path serves the
next; the re-match line passes one path to every run, as the studio does
for its takes, and so also reuses what is kept on that path (its features,
its holds: ``MotionPath.derived``).  With --ease, also the ease step
(retime.ease.ease_animation on the retimed result) alone and the two together.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from retime.camera import make_view  # noqa: E402
from retime.curves import Curve, Interp  # noqa: E402
from retime.paths import motion_path  # noqa: E402
from retime.retime import RetimeOptions, retime_animation  # noqa: E402
from retime.performance import Performance  # noqa: E402
from retime.scene import Animation, Channel, Node, Scene, Target  # noqa: E402


def make_case(n_keys: int = 50, n_perf: int = 5000, seed: int = 0):
    rng = np.random.default_rng(seed)
    t = np.arange(n_keys) * 0.25
    h = np.where(np.arange(n_keys) % 2 == 0, 2.0 * 0.97 ** np.arange(n_keys), 0.0)
    vals = np.column_stack([np.linspace(-5, 5, n_keys), h, np.zeros(n_keys)])
    scene = Scene([Node("Ball")], [Animation("a", [Channel(0, "translation", Curve.from_keys(t, vals, Interp.BEZIER))])])
    anim = scene.animations[0]
    vf = lambda w: make_view(scene, "front", w, 1280, 720)  # noqa: E731
    # the motion path gets 5,000 samples in all (uniform ones plus the key times)
    n_uniform = 5000 - n_keys
    view = motion_path(scene, anim, Target(0), vf, n_uniform).view
    new_t = np.concatenate([[0.0], np.cumsum(rng.uniform(0.1, 0.5, n_keys - 1))])
    perf = Animation("p", [Channel(0, "translation", anim.channels[0].curve.retimed(new_t)[0])])
    T = np.linspace(0, new_t[-1], n_perf)
    xy = view.project(scene.world_points(Target(0), T, perf)) + rng.normal(0, 0.7, (n_perf, 2))
    return scene, anim, vf, T, xy, n_uniform


def large(method: str, repeat: int) -> None:
    """The dense case: 400 keys, 40,000 path samples and take samples; ``method`` against min-max."""
    scene, anim, vf, T, xy, n_uniform = make_case(n_keys=400, n_perf=40000)
    n_uniform = 40000 - 400
    out = {}
    for m in dict.fromkeys([method, "minmax"]):
        opts = RetimeOptions(samples=n_uniform, method=m)
        retime_animation(scene, anim, Target(0), Performance(T, xy), opts, view_factory=vf, measure=False)  # warm up
        ts = []
        for _ in range(repeat):
            a = time.perf_counter()
            retime_animation(scene, anim, Target(0), Performance(T, xy), opts, view_factory=vf, measure=False)
            ts.append(time.perf_counter() - a)
        out[m] = float(np.median(ts)) * 1e3
        print(f"400 keys, 40,000 samples, {m}: median {out[m]:.1f} ms over {repeat} runs")
    if method != "minmax":
        print(f"ratio {method} / minmax: {out[method] / out['minmax']:.1f}x (target: under 100 ms and within 10x)")


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--repeat", type=int, default=40)
    ap.add_argument("--method", default="minmax", help="correspondence method (default minmax, the paper's)")
    ap.add_argument("--ease", action="store_true", help="also time --ease (retime.ease) on the retimed result")
    ap.add_argument("--large", action="store_true",
                    help="also the 400-key case (40,000-sample path and take), the method against min-max in the "
                         "same run (targets: under 100 ms and within 10x min-max)")
    args = ap.parse_args()
    if args.large:
        large(args.method, max(3, args.repeat // 8))
    scene, anim, vf, T, xy, n_uniform = make_case()
    opts = RetimeOptions(samples=n_uniform, method=args.method)
    res = retime_animation(scene, anim, Target(0), Performance(T, xy), opts, view_factory=vf)  # warm up
    times, refs = [], []
    curve = anim.channels[0].curve
    q = np.linspace(curve.start, curve.end, 5000)
    for _ in range(args.repeat):
        a = time.perf_counter()
        res = retime_animation(scene, anim, Target(0), Performance(T, xy), opts, view_factory=vf)
        b = time.perf_counter()
        curve.evaluate(q)
        c = time.perf_counter()
        times.append(b - a)
        refs.append(c - b)
    # live re-matching: the motion path sampled once, the take re-matched (what an interactive view does)
    from retime.paths import motion_path as _mp

    mp = _mp(scene, anim, Target(0), vf, n_uniform)
    live = []
    for _ in range(args.repeat):
        a = time.perf_counter()
        retime_animation(scene, anim, Target(0), Performance(T, xy), opts, view_factory=vf, motion=mp, measure=False)
        live.append(time.perf_counter() - a)
    live_ms = np.array(live) * 1e3
    times_ms = np.array(times) * 1e3
    ref_ms = np.array(refs) * 1e3
    print(f"case: {curve.n_keys} keys, motion path {len(res.motion.t)} samples, performance {len(T)} samples, "
          f"{len(res.correspondence.pairs)} correspondences ({res.correspondence.method})")
    print(f"retime step: median {np.median(times_ms):.2f} ms, p90 {np.percentile(times_ms, 90):.2f} ms "
          f"over {args.repeat} runs (budget 16 ms)")
    print(f"re-match with the motion path cached, no deviation check: median {np.median(live_ms):.2f} ms, "
          f"p90 {np.percentile(live_ms, 90):.2f} ms")
    print(f"reference (evaluate the curve at 5,000 times): median {np.median(ref_ms):.3f} ms")
    print(f"ratio retime / reference: {np.median(times_ms) / np.median(ref_ms):.1f}x")
    print(f"path deviation after retiming: {res.deviation['max_pixels']:.2e} px")
    if args.ease:
        from retime.ease import ease_animation

        def ease(measure: bool):
            return ease_animation(res.scene, res.animation, Target(0), res.motion.view, res.timing, res.offset,
                                  measure=measure)

        ease(True)  # warm up
        for measure in (True, False):
            et = []
            for _ in range(args.repeat):
                a = time.perf_counter()
                e = ease(measure)
                et.append(time.perf_counter() - a)
            et_ms = np.array(et) * 1e3
            what = "with its path check" if measure else "without the path check"
            print(f"ease step {what}: median {np.median(et_ms):.2f} ms, p90 {np.percentile(et_ms, 90):.2f} ms; "
                  f"retime + ease: median {np.median(times_ms) + np.median(et_ms):.2f} ms "
                  f"({np.median(et_ms) / np.median(ref_ms):.1f}x the reference for the ease alone)")
        e = ease(True)
        print(f"path deviation after easing: {e.deviation['max_pixels']:.2e} px; " + "; ".join(e.notes))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
