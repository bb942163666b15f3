"""Ease from the performer's speed: the path never moves, keys never move, speeds near a stop follow the take."""

from __future__ import annotations

import json
import shutil

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from scipy.spatial.distance import directed_hausdorff

import recordings
from perftime.cli import main
from retime.camera import make_view
from retime.curves import Curve, Interp, TangentMode
from retime.ease import MAX_SPAN, MIN_HANDLE, ease_animation
from retime.errors import RetimeError
from scenefiles.native import save_native
from retime.paths import TimingPath, motion_path
from retime.retime import retime_animation
from retime.performance import Performance
from retime.scene import Animation, Channel, Node, Scene, Target
from retime.subdivide import INSERTED
from scenes import random_scene

W, H = 1280, 720


def _factory(scene, anim, spec="front"):
    return lambda w: make_view(scene, spec, w, W, H, anim)


def _random_take(rng, motion):
    """The motion path itself, reached at times of a random monotone warp (pauses and rushes)."""
    t = motion.t
    rate = np.exp(rng.normal(0, 0.8, 6))
    knots = np.linspace(t[0], t[-1], rate.shape[0] + 1)
    T = np.concatenate([[0.0], np.cumsum(np.diff(t) / np.interp(t[1:], knots[1:], rate))])
    return TimingPath.from_arrays(T, motion.screen, 1.5)


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(seed=st.integers(0, 2**32 - 1), style=st.sampled_from(["auto", "bezier2d", "mixed", "hermite"]),
       hierarchy=st.booleans(), shared=st.booleans(), follower=st.booleans())
def test_ease_keeps_the_path_and_the_keys(seed, style, hierarchy, shared, follower):
    rng = np.random.default_rng(seed)
    scene, target = random_scene(rng, style, hierarchy=hierarchy, off_centre=True, shared_times=shared)
    if not follower:
        target = Target(target.node)  # at the node's origin: its own rotation does not move it
    anim = scene.animations[0]
    motion = motion_path(scene, anim, target, _factory(scene, anim), 1500)
    if motion.arc[-1] <= 0:
        return
    timing = _random_take(rng, motion)
    try:
        e = ease_animation(scene, anim, target, motion.view, timing, float(motion.t[0]))
    except RetimeError as exc:
        assert str(exc).startswith("--ease: no key of the target can ease")
        return
    # keys, values and value handles untouched; only handle time offsets change -- or, for glTF CUBICSPLINE
    # spans, keys inserted by exact subdivision (the original keys kept, the curve still Hermite)
    for old, new in zip(anim.channels, e.animation.channels):
        a, b = old.curve, new.curve
        ins = b.meta.get(INSERTED, [])
        if ins:
            keep = np.setdiff1d(np.arange(b.n_keys), ins)
            assert np.array_equal(a.times, b.times[keep]) and np.array_equal(a.values, b.values[keep])
            assert b.is_hermite(rtol=1e-7) or not a.meta.get("hermite")
            b.validate()
            continue
        for name in ("times", "values", "in_dv", "out_dv", "interp"):
            assert np.array_equal(getattr(a, name), getattr(b, name)), name
        b.validate()
        changed = (a.out_dt != b.out_dt) | (a.in_dt != b.in_dt)
        assert not np.any(changed & (a.interp != Interp.BEZIER) & (np.roll(a.interp, 1) != Interp.BEZIER))
    for sg in e.segments:
        if sg.status == "ok":
            assert sg.a_new >= MIN_HANDLE - 1e-12 and sg.c_new >= MIN_HANDLE - 1e-12
            assert sg.a_new + sg.c_new <= MAX_SPAN + 1e-12
    # the same path: exactly, point for point at the same curve parameter ...
    assert e.deviation["max_world"] <= 1e-9 * max(motion.world_size, 1e-9)
    # ... and as sets of dense samples, measured without that map (bounded by the sample spacing)
    t = np.linspace(motion.t[0], motion.t[-1], 6000)
    old = scene.world_points(target, t, anim)
    new = e.scene.world_points(target, t, e.animation)
    spacing = max(np.max(np.linalg.norm(np.diff(old, axis=0), axis=1)),
                  np.max(np.linalg.norm(np.diff(new, axis=0), axis=1)))
    d = max(directed_hausdorff(old, new)[0], directed_hausdorff(new, old)[0])
    assert d <= spacing + 1e-9 * max(motion.world_size, 1e-9)
    # the time map is monotone and keeps the keys of the channels that move the target
    m = e.time_map(t)
    assert np.all(np.diff(m) >= 0)
    keys = np.unique(np.concatenate([c.curve.times for c in scene.driving_channels(target, anim)]))
    assert np.allclose(e.time_map(keys), keys, rtol=0, atol=1e-12)


def _stop_scene(short: float = 0.1) -> tuple[Scene, Target]:
    """A ball through four keys; the handle entering key 2 is short (the path's tangent there is slow)."""
    t = np.array([0.0, 1.0, 2.0, 3.0])
    v = np.array([[0, 0, 0], [1, 0.6, 0], [2, 0, 0], [3, 0.5, 0]], float)
    h = np.diff(t)
    chord = np.diff(v, axis=0)
    out_dv, in_dv = np.zeros((4, 3)), np.zeros((4, 3))
    out_dv[:-1], in_dv[1:] = chord / 3, -chord / 3
    in_dv[2] = -chord[1] * short
    c = Curve(times=t, values=v, interp=Interp.BEZIER, in_dt=np.r_[0, -h / 3], in_dv=in_dv,
              out_dt=np.r_[h / 3, 0], out_dv=out_dv, mode=TangentMode.FIXED, joined=False)
    spin = Curve.from_keys(t, np.array([[0, 0, 0, 1.0], [0, 0, 0.6, 0.8], [0, 0, 1.0, 0], [0, 0, 0.6, -0.8]]),
                           Interp.BEZIER, kind="quaternion", mode=TangentMode.FIXED)
    spin.out_dt[:], spin.in_dt[:] = c.out_dt, c.in_dt  # the same timing handles: it can ease with the motion
    return Scene(nodes=[Node("Ball")], animations=[Animation("a", [Channel(0, "translation", c),
                                                                    Channel(0, "rotation", spin)])]), Target(0)


def _stopping_take(scene, target, stop_at=2.0):
    """The path traced slowing to a near stop into the key at ``stop_at`` and leaving it at twice the speed."""
    anim = scene.animations[0]
    motion = motion_path(scene, anim, target, _factory(scene, anim), 4000)
    tt = np.linspace(0, 3, 30001)
    g = np.where(tt < stop_at, 1 - 0.97 * np.exp(-((tt - stop_at) / 0.2) ** 2), 2.0)
    T = np.concatenate([[0], np.cumsum(np.diff(tt) / g[1:])])
    keep = np.r_[0, np.nonzero(np.diff(np.floor(T * 200)) > 0)[0] + 1]  # about 200 Hz
    return T[keep], motion.view.project(scene.world_points(target, tt[keep], anim))


def _speeds(view, scene, anim, target, t0, t1, n=30001):
    q = np.linspace(t0, t1, n)
    p = view.project(scene.world_points(target, q, anim))
    return q[1:], np.linalg.norm(np.diff(p, axis=0), axis=1) / np.diff(q)


def test_a_take_that_stops_into_a_key_gives_an_ease_in():
    scene, target = _stop_scene()
    anim = scene.animations[0]
    T, xy = _stopping_take(scene, target)
    res = retime_animation(scene, anim, target, Performance(T, xy), view_factory=_factory(scene, anim))
    e = ease_animation(res.scene, res.animation, target, res.motion.view, res.timing, res.offset)
    k = e.keys[2].time
    view = res.motion.view

    def ratio(qs, sp, a, b):
        return sp[(qs > a) & (qs <= b)].mean() / np.median(sp)

    q, before = _speeds(view, res.scene, res.animation, target, e.keys[0].time, e.keys[-1].time)
    q, after = _speeds(view, e.scene, e.animation, target, e.keys[0].time, e.keys[-1].time)
    qt, take = res.timing.t[1:], np.diff(res.timing.arc) / np.diff(res.timing.t)
    kt = k - res.offset
    r_take = ratio(qt, take, kt - 0.04, kt)
    r_before, r_after = ratio(q, before, k - 0.04, k), ratio(q, after, k - 0.04, k)
    assert r_take < 0.05  # the take nearly stops
    assert r_after < 0.5 * r_before  # an ease-in where there was none
    assert abs(r_after - r_take) <= 0.15 + 0.25 * r_take  # the bound, over the 40 ms before the key
    # the path did not move, and the rotation kept in step with the motion (same curve parameter)
    assert e.deviation["max_pixels"] < 1e-9
    assert e.animation.channels[1].curve.in_dt[2] == e.animation.channels[0].curve.in_dt[2]


def test_an_even_take_leaves_even_keys_alone():
    """A take at the animation's own timing asks for the speeds it already has."""
    scene, target = _stop_scene(short=1 / 3)
    anim = scene.animations[0]
    motion = motion_path(scene, anim, target, _factory(scene, anim), 4000)
    timing = TimingPath.from_arrays(motion.t, motion.screen, 0.0)
    e = ease_animation(scene, anim, target, motion.view, timing, 0.0)
    for sg in e.segments:
        assert sg.a_new == pytest.approx(sg.a, rel=0.02) and sg.c_new == pytest.approx(sg.c, rel=0.02)


def test_linear_keys_cannot_ease():
    t = np.array([0.0, 1.0, 2.0])
    c = Curve.from_keys(t, np.array([[0, 0, 0], [1, 1, 0], [2, 0, 0.0]]), Interp.LINEAR)
    scene = Scene(nodes=[Node("Box")], animations=[Animation("a", [Channel(0, "translation", c)])])
    anim = scene.animations[0]
    motion = motion_path(scene, anim, Target(0), _factory(scene, anim), 500)
    timing = TimingPath.from_arrays(motion.t, motion.screen, 0.0)
    with pytest.raises(RetimeError, match="LINEAR or STEP, which have no handles"):
        ease_animation(scene, anim, Target(0), motion.view, timing, 0.0)


# ------------------------------------------------------------------ the command line
def run(argv, capsys):
    code = main([str(a) for a in argv])
    out, err = capsys.readouterr()
    return code, out, err


def _take_csv(path, T, xy):
    path.write_text("t,x,y\n" + "".join(f"{float(a)!r},{float(b)!r},{float(c)!r}\n" for a, b, c in zip(T, xy[:, 0], xy[:, 1])))


def test_cli_ease_writes_eased_handles_and_reports_speeds(tmp_path, capsys):
    scene, target = _stop_scene()
    save_native(scene, tmp_path / "ball.perftime.json")
    T, xy = _stopping_take(scene, target)
    _take_csv(tmp_path / "take.csv", T, xy)
    code, out, err = run(["retime", tmp_path / "ball.perftime.json", tmp_path / "take.csv", "--ease", "-o",
                          tmp_path / "out.perftime.json", "--report", tmp_path / "r.json", "-q"], capsys)
    assert code == 0, err
    assert "note: ease:" in out
    rep = json.loads((tmp_path / "r.json").read_text())
    assert rep["deviation"]["max_pixels"] < 1e-9
    k2 = rep["ease"]["keys"][2]
    assert k2["after_in"] < 0.5 * k2["before_in"]
    from scenefiles.native import load_native

    got = load_native(tmp_path / "out.perftime.json").animations[0].channels[0].curve
    h = got.times[2] - got.times[1]
    assert -got.in_dt[2] / h > 0.5  # a long time handle into the stop: the ease-in


@pytest.fixture()
def bounce(tmp_path):
    for name in ("bounce.gltf", "bounce.bin", "bounce-performance.csv"):
        shutil.copy(recordings.path("bounce", name), tmp_path / name)
    return tmp_path


def test_cli_ease_of_cubicspline_keys_into_a_perftime_scene(bounce, capsys):
    """A perftime scene holds 2-D handles, so glTF CUBICSPLINE keys can ease when written as one."""
    code, out, err = run(["retime", bounce / "bounce.gltf", bounce / "bounce-performance.csv", "--ease", "-o",
                          bounce / "out.perftime.json", "--report", bounce / "r.json", "-q"], capsys)
    assert code == 0, err
    rep = json.loads((bounce / "r.json").read_text())
    assert rep["deviation"]["max_pixels"] < 1e-9
    assert any(s["status"] == "ok" and s["handles_after"] != s["handles_before"] for s in rep["ease"]["segments"])
    from scenefiles.native import load_native

    chans = load_native(bounce / "out.perftime.json").animations[0].channels
    assert chans[0].curve.meta["hermite"] is False  # the file says it no longer fits CUBICSPLINE
    # the ball's rotation (LINEAR, keyed with its motion) cannot ease: it keeps its keys at the new times
    assert np.all(chans[1].curve.interp[:-1] == Interp.LINEAR)
    assert np.array_equal(chans[0].curve.times, chans[1].curve.times)


def test_cli_ease_of_cubicspline_keys_into_gltf_splits_them_exactly(bounce, capsys):
    """glTF CUBICSPLINE is Hermite in uniform time: --ease into a glTF file inserts keys at exact subdivision
    points, in every channel keyed with the span (the ball's LINEAR rotation too); the path stays the same."""
    from scenefiles import load_scene

    base = ["retime", bounce / "bounce.gltf", bounce / "bounce-performance.csv", "-q", "--force"]
    code, out, err = run(base + ["-o", bounce / "plain.gltf"], capsys)
    assert code == 0, err
    code, out, err = run(base + ["--ease", "-o", bounce / "out.gltf", "--report", bounce / "r.json"], capsys)
    assert code == 0, err
    assert "exact split(s)" in out and "CUBICSPLINE" in out
    rep = json.loads((bounce / "r.json").read_text())
    segs = rep["ease"]["segments"]
    cuts = [c for s in segs for c in s["cuts"]]
    assert cuts and all(s["status"] == "split" for s in segs if s["status"] != "still")
    plain = load_scene(bounce / "plain.gltf").scene
    eased = load_scene(bounce / "out.gltf").scene
    p_ch, e_ch = plain.animations[0].channels, eased.animations[0].channels
    assert [c.curve.n_keys for c in e_ch] == [c.curve.n_keys + len(cuts) for c in p_ch]
    js = json.loads((bounce / "out.gltf").read_text())
    assert js["animations"][0]["samplers"][0]["interpolation"] == "CUBICSPLINE"
    assert e_ch[0].curve.is_hermite(rtol=1e-6)
    # the same path: the eased file at the time each point is reached again, against the plain retiming (32-bit)
    xs = [rep_t for s in segs for rep_t in [s["t0"]] + [c["old"] for c in s["cuts"]]] + [segs[-1]["t1"]]
    ys = [rep_t for s in segs for rep_t in [s["t0"]] + [c["new"] for c in s["cuts"]]] + [segs[-1]["t1"]]
    t = np.linspace(xs[0], xs[-1], 20001)
    for pc, ec in zip(p_ch, e_ch):
        np.testing.assert_allclose(ec.curve.evaluate(np.interp(t, xs, ys)), pc.curve.evaluate(t), atol=2e-5)
    # the original keys keep their values and new times; the inserted ones sit between them
    new_keys = e_ch[0].curve.times
    assert np.all(np.isin(np.float32(p_ch[0].curve.times), np.float32(new_keys)))


def test_cli_ease_on_linear_is_one_line_exit_2(tmp_path, capsys):
    t = np.array([0.0, 1.0, 2.0])
    c = Curve.from_keys(t, np.array([[0, 0, 0], [1, 1, 0], [2, 0, 0.0]]), Interp.LINEAR)
    save_native(Scene(nodes=[Node("Box")], animations=[Animation("a", [Channel(0, "translation", c)])]),
                tmp_path / "lin.perftime.json")
    code, out, err = run(["path", tmp_path / "lin.perftime.json", "-o", tmp_path / "lin.csv"], capsys)
    assert code == 0, err
    code, out, err = run(["retime", tmp_path / "lin.perftime.json", tmp_path / "lin.csv", "--ease", "-o",
                          tmp_path / "out.perftime.json"], capsys)
    assert code == 2 and len(err.strip().splitlines()) == 1
    assert "LINEAR or STEP" in err and not (tmp_path / "out.perftime.json").exists()
    code, out, err = run(["retime", tmp_path / "lin.perftime.json", tmp_path / "lin.csv", "--ease",
                          "--ease-window", "0", "-o", tmp_path / "out.perftime.json"], capsys)
    assert code == 2 and "--ease-window" in err


@settings(max_examples=60, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), style=st.sampled_from(["hermite", "bezier2d", "linear", "step", "slerp"]))
def test_an_exact_split_leaves_the_curve_as_it_was(seed, style):
    """retime.subdivide: de Casteljau for Bezier (Hermite pieces stay Hermite), the value at the cut for LINEAR
    (slerp for quaternions) and STEP; moving the new keys re-parametrises each piece linearly, nothing else."""
    from retime.subdivide import moved_split, split_curve

    rng = np.random.default_rng(seed)
    n = int(rng.integers(2, 7))
    t = np.cumsum(np.concatenate([[rng.uniform(0, 1)], rng.uniform(0.1, 1.0, n - 1)]))
    d = 4 if style == "slerp" else 3
    v = rng.normal(size=(n, d))
    if style == "hermite":
        c = Curve.from_hermite(t, v, rng.normal(size=(n, d)), rng.normal(size=(n, d)))
    elif style == "bezier2d":
        c = Curve.from_keys(t, v, Interp.BEZIER)
        c.out_dt[:-1] *= rng.uniform(0.1, 1.4, n - 1)
        c.in_dt[1:] *= rng.uniform(0.1, 1.4, n - 1)
        c.out_dv *= rng.uniform(0.5, 2.0, (n, 1))
    elif style == "slerp":
        c = Curve.from_keys(t, v / np.linalg.norm(v, axis=1, keepdims=True), Interp.LINEAR, kind="quaternion")
    else:
        c = Curve.from_keys(t, v, Interp.LINEAR if style == "linear" else Interp.STEP)
    k = rng.integers(0, n - 1, 3)
    at = np.unique(t[k] + rng.uniform(0.05, 0.95, 3) * (t[k + 1] - t[k]))
    sp = split_curve(c, at)
    q = np.linspace(t[0] - 0.1, t[-1] + 0.1, 4001)
    np.testing.assert_allclose(sp.evaluate(q), c.evaluate(q), rtol=0, atol=1e-12 * (1 + np.abs(v).max()))
    assert sp.n_keys == n + at.size and len(sp.meta["inserted_keys"]) == at.size
    keep = np.setdiff1d(np.arange(sp.n_keys), sp.meta["inserted_keys"])
    assert np.array_equal(sp.times[keep], c.times) and np.array_equal(sp.values[keep], c.values)
    if style == "hermite":
        assert sp.is_hermite(rtol=1e-9)
    # moved: each new key to a time between its neighbours; the curve at the mapped time is the old one
    lo = np.array([t[t < a].max() for a in at])
    hi = np.array([t[t > a].min() for a in at])
    new = lo + rng.uniform(0.2, 0.8, at.size) * (hi - lo)
    if np.all(np.diff(np.sort(np.concatenate([t, new]))) > 0) and len(set(np.searchsorted(t, at))) == at.size:
        mv = moved_split(c, list(zip(at, new)))
        xs, ys = np.concatenate([t, at]), np.concatenate([t, new])
        o = np.argsort(xs)
        tt = np.linspace(t[0], t[-1], 4001)
        np.testing.assert_allclose(mv.evaluate(np.interp(tt, xs[o], ys[o])), c.evaluate(tt), rtol=0,
                                   atol=1e-10 * (1 + np.abs(v).max()))
        if style == "hermite":
            assert mv.is_hermite(rtol=1e-7)


def test_a_take_that_stops_into_a_cubicspline_key_gives_an_ease_in_by_a_split():
    """The same stop, the curves as glTF CUBICSPLINE reads them (Hermite, kept Hermite): a key inserted 40 ms before
    the stop, so those 40 ms are covered at the take's mean speed there (scaled to the path: path arc / take arc
    between the two keys), measured here on the eased animation; the rest of the segment keeps uniform time."""
    scene, target = _stop_scene(short=1 / 3)
    anim = scene.animations[0]
    for ch in anim.channels:  # Hermite: every handle a third of its segment in time
        c = ch.curve
        h = np.diff(c.times)
        c.out_dt[:-1], c.in_dt[1:] = h / 3, -h / 3
        c.meta["hermite"] = True
    T, xy = _stopping_take(scene, target)
    res = retime_animation(scene, anim, target, Performance(T, xy), view_factory=_factory(scene, anim))
    e = ease_animation(res.scene, res.animation, target, res.motion.view, res.timing, res.offset)
    k = e.keys[2].time
    into = [sg for sg in e.segments if sg.t1 == k][0]
    assert into.status == "split" and any(abs(c[2] - (k - 0.04)) < 1e-12 for c in into.cuts)
    view = res.motion.view
    q, before = _speeds(view, res.scene, res.animation, target, into.t0, into.t1)
    q, after = _speeds(view, e.scene, e.animation, target, into.t0, into.t1)
    arc_path = np.sum(before * np.diff(np.linspace(into.t0, into.t1, 30001)))
    tk = np.interp([into.t0 - res.offset, k - res.offset - 0.04, k - res.offset], res.timing.t, res.timing.arc)
    wanted = (tk[2] - tk[1]) / 0.04 * arc_path / (tk[2] - tk[0])
    last = (q > k - 0.04) & (q <= k)
    assert after[last].mean() == pytest.approx(wanted, rel=0.02)
    assert after[last].mean() < 0.5 * before[last].mean()  # an ease-in where there was none
    # both channels split at the same times, still Hermite, the path unchanged
    c0, c1 = e.animation.channels[0].curve, e.animation.channels[1].curve
    assert np.array_equal(c0.times, c1.times) and c0.is_hermite(rtol=1e-7) and c1.is_hermite(rtol=1e-7)
    assert e.deviation["max_pixels"] < 1e-9


@pytest.mark.parametrize("seed", range(6))
def test_the_compiled_bezier_time_solve_is_the_numpy_loop_bit_for_bit(seed):
    """retime.curves.solve_bezier_time runs compiled when numba is there (the ease's path check evaluates eased
    curves through it); its result must be the numpy loop's, bit for bit, including the points that only converge
    by bisection (a parameter at a key, a root on a bisection midpoint, times rounded at a large offset)."""
    from retime.curves import solve_bezier_time
    from retime.jit import numba_available, without_numba

    if not numba_available():
        pytest.skip("numba is not installed: only the numpy loop runs")
    rng = np.random.default_rng(seed)
    m = 2500
    a, b = rng.uniform(0, 1, m), rng.uniform(0, 1, m)
    a[:300], b[:300] = 1 / 3, 2 / 3
    u = rng.uniform(0, 1, m)
    u[rng.integers(0, m, 400)] = rng.choice([0.0, 1.0, 0.5, 0.125], 400)
    s16 = rng.integers(0, 17, 500) / 16
    t0, h = rng.uniform(0, 50, 500), rng.uniform(0.01, 1, 500)
    w = 1 - s16
    u[-500:] = ((t0 + h * (3 * a[-500:] * s16 * w * w + 3 * b[-500:] * s16 * s16 * w + s16 ** 3)) - t0) / h
    with without_numba():
        want = solve_bezier_time(a, b, u)
    assert np.array_equal(solve_bezier_time(a, b, u), want)
