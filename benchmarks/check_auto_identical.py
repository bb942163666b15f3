"""Record, or compare exactly, everything the ``auto`` correspondence produces on a fixed set of inputs.

    python benchmarks/check_auto_identical.py --save /tmp/auto_before.json
    python benchmarks/check_auto_identical.py --compare /tmp/auto_before.json

A speed-up of ``auto`` must not change a single result.  The inputs:

- the 105 cases of ``benchmarks/bench_correspondence_accuracy.py`` (3 seeds);
- the case of ``benchmarks/bench_retime.py``;
- the bundled ``recordings/bounce`` scene and its performance CSV (as ``perftime demo`` runs it);
- 50 random scenes of ``tests/scenes.py`` performed at a random timing (clean, similarity-transformed,
  noisy with overshoot), a few random strokes, and pinned matches;
- a few 3-D takes (``take3d=match3d``, the robust matcher in 3-D).

For each: every pair (motion, timing, kind, confidence, pinned), the notes, the
transform and the confidence of ``correspond("auto", ...)`` and of the
retiming's own correspondence, and every key's new time.  Floats are stored
with ``float.hex``: the comparison is ``==``, bit for bit.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "benchmarks"))

W, H = 1280, 720


def _f(x) -> str:
    return float(x).hex()


def _transform(tr) -> object:
    if tr is None:
        return None
    out = {"type": type(tr).__name__, "scale": _f(tr.scale)}
    if hasattr(tr, "R"):
        out["R"] = [_f(v) for v in np.asarray(tr.R).ravel()]
    else:
        out["angle"] = _f(tr.angle)
    out["shift"] = [_f(v) for v in np.asarray(tr.shift).ravel()]
    return out


def _corr(c) -> dict:
    return {
        "method": c.method,
        "pairs": [[int(p.motion), int(p.timing), int(p.kind), _f(p.confidence), bool(p.pinned)] for p in c.pairs],
        "notes": list(c.notes),
        "transform": _transform(c.transform),
        "confidence": _f(c.confidence),
    }


def _result(res, direct: bool = True) -> dict:
    from retime.correspondence import correspond

    out = {
        "keys": [[k.channel, int(k.index), _f(k.old), _f(k.new)] for k in res.keys],
        "offset": _f(res.offset),
        "notes": list(res.notes),
        "retime_corr": _corr(res.correspondence),
    }
    if direct:
        try:
            out["correspond"] = _corr(correspond("auto", res.motion, res.timing))
        except Exception as exc:  # noqa: BLE001 - recorded as an outcome
            out["correspond"] = f"error: {type(exc).__name__}: {exc}"
    return out


def _safe(fn) -> object:
    try:
        return fn()
    except Exception as exc:  # noqa: BLE001 - an error is an outcome too
        return f"error: {type(exc).__name__}: {exc}"


def accuracy_cases(out: dict) -> None:
    import bench_correspondence_accuracy as bca
    from retime.retime import RetimeOptions, retime_animation
    from retime.performance import Performance

    for shape, cond, seed in bca.suite(3):
        case = bca.make_case(shape, cond, seed)
        out[f"acc/{shape}/{cond}/{seed}"] = _safe(lambda case=case: _result(retime_animation(
            case.scene, case.scene.animations[0], case.target, Performance(case.t, case.xy),
            RetimeOptions(method="auto", samples=2000), view_factory=lambda w: case.view, measure=False)))


def bench_retime_case(out: dict) -> None:
    import bench_retime as br
    from retime.retime import RetimeOptions, retime_animation
    from retime.performance import Performance
    from retime.scene import Target

    scene, anim, vf, T, xy, n_uniform = br.make_case()
    res = retime_animation(scene, anim, Target(0), Performance(T, xy),
                           RetimeOptions(samples=n_uniform, method="auto"), view_factory=vf)
    out["bench_retime"] = _result(res)


def bounce_case(out: dict) -> None:
    import recordings
    from perftime.cmd_retime import do_retime

    ns = argparse.Namespace(target="Ball", animation=None, view="front", viewport="1280x720", method="auto",
                            feature_gap=None, start=None, fps=None, snap=False, pin=[])
    scene = recordings.path("bounce", "bounce.gltf")
    perf = recordings.path("bounce", "bounce-performance.csv")
    _, res, _, _ = do_retime(ns, scene, perf, None)
    out["bounce"] = _result(res)
    ns.pin = ["1.0:1.2"]
    out["bounce_pinned"] = _safe(lambda: _result(do_retime(ns, scene, perf, None)[1], direct=False))


def random_cases(out: dict, count: int = 50) -> None:
    from retime.camera import make_view
    from retime.correspondence import correspond
    from retime.paths import TimingPath, motion_path
    from retime.retime import RetimeOptions, retime_animation
    from retime.performance import Performance
    from tests.scenes import STYLES
    from tests.test_correspondence_clean import clean_take

    for k in range(count):
        rng = np.random.default_rng(1000 + k)
        seed = int(rng.integers(0, 2**31))
        style = STYLES[k % len(STYLES)]
        hierarchy, shared = bool(k % 3 == 0), bool(k % 2 == 0)
        variant = ("clean", "similarity", "noisy")[k % 3]

        def run(seed=seed, style=style, hierarchy=hierarchy, shared=shared, variant=variant, rng=rng):
            scene, anim, target, view, t, xy, _ = clean_take(seed, style, hierarchy, shared)
            xy = xy.copy()
            size = float(np.linalg.norm(np.ptp(xy, axis=0))) or 1.0
            if variant == "similarity":
                a, s = rng.uniform(-0.6, 0.6), rng.uniform(0.6, 1.6)
                R = np.array([[np.cos(a), -np.sin(a)], [np.sin(a), np.cos(a)]])
                c = xy.mean(axis=0)
                xy = (xy - c) @ R.T * s + c + rng.uniform(-50, 50, 2)
            elif variant == "noisy":
                xy = xy + rng.normal(0, 0.003 * size, xy.shape)
                d0 = xy[0] - xy[min(20, len(xy) - 1)]
                d0 = d0 / max(np.linalg.norm(d0), 1e-12)
                pre = xy[0] + d0 * (0.05 * size) * np.linspace(1, 0, 40, endpoint=False)[:, None]
                t = np.concatenate([t[0] - 1e-3 * np.arange(40, 0, -1), t])
                xy = np.vstack([pre, xy])
            res = retime_animation(scene, anim, target, Performance(t, xy),
                                   RetimeOptions(samples=1500, method="auto"), view_factory=lambda w: view)
            r = _result(res)
            mp, tp = res.motion, res.timing
            if len(mp.t) > 20 and len(tp.t) > 20:
                pins = [(len(mp.t) // 2, len(tp.t) // 2)]
                r["pinned"] = _safe(lambda: _corr(correspond("auto", mp, tp, pins=pins)))
            return r

        out[f"random/{k}/{style}/{variant}"] = _safe(run)

    # random strokes against random scenes (as tests/test_correspondence_properties.py draws them)
    from tests.scenes import random_scene

    for k in range(16):
        rng = np.random.default_rng(5000 + k)
        style = STYLES[k % len(STYLES)]
        kind = ("random", "backwards", "partial", "dot")[k % 4]

        def stroke(rng=rng, style=style, kind=kind):
            scene, target = random_scene(rng, style, hierarchy=bool(rng.integers(2)), off_centre=True,
                                         shared_times=False)
            anim = scene.animations[0]
            mp = motion_path(scene, anim, target, lambda w: make_view(scene, "front", w, W, H), 600)
            n = int(rng.integers(5, 300))
            t = np.cumsum(rng.uniform(0.001, 0.03, n))
            if kind == "random":
                xy = np.cumsum(rng.normal(size=(n, 2)) * 8, axis=0) + [W / 2, H / 2]
            elif kind == "backwards":
                xy = mp.screen[np.linspace(len(mp.t) - 1, 0, n).astype(int)] + rng.normal(0, 2, (n, 2))
            elif kind == "partial":
                a, b = sorted(rng.uniform(0, 1, 2))
                idx = np.linspace(a, max(b, a + 0.05), n) * (len(mp.t) - 1)
                xy = mp.screen[np.clip(idx.astype(int), 0, len(mp.t) - 1)] + rng.normal(0, 1, (n, 2))
            else:
                xy = np.array([W / 2, H / 2]) + rng.normal(0, 0.5, (n, 2))
            tp = TimingPath.from_arrays(t, xy)
            r = {"plain": _safe(lambda: _corr(correspond("auto", mp, tp)))}
            if len(tp.t) > 10:
                pins = [(int(len(mp.t) * 0.5), int(len(tp.t) * 0.4))]
                r["pinned"] = _safe(lambda: _corr(correspond("auto", mp, tp, pins=pins)))
            return r

        out[f"stroke/{k}/{style}/{kind}"] = _safe(stroke)


def take3d_cases(out: dict) -> None:
    from retime.camera import preset_view
    from retime.retime import RetimeOptions, retime_animation
    from retime.performance import Performance
    from tests.test_take3d import bounce3d, helix, make_take

    for k, (maker, facing) in enumerate([(lambda: helix("z"), False), (lambda: helix("y"), True),
                                         (bounce3d, True), (lambda: helix("z", 1.5), False)]):
        scene, target, keys = maker()
        tau, cam, _ = make_take(scene, target, keys, np.random.default_rng(40 + k), facing=facing)
        for mode in ("match3d", "project"):
            out[f"take3d/{k}/{mode}"] = _safe(lambda scene=scene, target=target, tau=tau, cam=cam, mode=mode: _result(
                retime_animation(scene, scene.animations[0], target, Performance(tau, cam[:, :2], z=cam[:, 2]),
                                 RetimeOptions(take3d=mode),
                                 view_factory=lambda w, scene=scene: preset_view("front", w, W, H)), direct=False))


def collect() -> dict:
    out: dict = {}
    accuracy_cases(out)
    bench_retime_case(out)
    bounce_case(out)
    random_cases(out)
    take3d_cases(out)
    return out


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    g = ap.add_mutually_exclusive_group(required=True)
    g.add_argument("--save", type=Path)
    g.add_argument("--compare", type=Path)
    args = ap.parse_args()
    got = collect()
    if args.save:
        args.save.write_text(json.dumps(got, indent=0, sort_keys=True))
        n_err = sum(1 for v in got.values() if isinstance(v, str))
        print(f"saved {len(got)} cases ({n_err} recorded as errors) to {args.save}")
        return 0
    ref = json.loads(args.compare.read_text())
    got = json.loads(json.dumps(got, sort_keys=True))  # same normalisation as the saved file
    bad = [k for k in sorted(set(ref) | set(got)) if ref.get(k) != got.get(k)]
    for k in bad[:20]:
        print(f"DIFFERENT: {k}")
    print(f"{len(ref)} cases compared: {len(ref) - len(bad) if not bad else len(bad)} "
          f"{'identical' if not bad else 'differ'}")
    return 1 if bad else 0


if __name__ == "__main__":
    raise SystemExit(main())
