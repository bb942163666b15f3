"""Partial retakes: a span performed again, spliced into the current timing (retime.partial)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from retime.camera import make_view
from retime.errors import RetimeError
from scenefiles import load_scene
from retime.partial import identity_warp, retime_span, span_motion, splice_warps
from retime.performance import Performance
from retime.paths import motion_path
from retime.retime import RetimeOptions, apply_warp, retime_animation
from retime.scene import Target
from retime.warp import TimeWarp

ROOT = Path(__file__).resolve().parents[1]
W, H = 1280, 720


# --------------------------------------------------------------------------- splice_warps, by itself
def random_warp(rng, old):
    return TimeWarp(old, rng.uniform(-3, 3) + np.concatenate([[0.0], np.cumsum(np.diff(old) * rng.uniform(0.2, 4, old.size - 1))]))


def smoothstep_bounds(base, take, k0, k1):
    """Slope of a knot interval [k0, k1] under base and under take (both linear there)."""
    sb = (base(k1) - base(k0))[0] / (k1 - k0)
    st_ = (take(k1) - take(k0))[0] / (k1 - k0)
    return min(sb, st_), max(sb, st_)


@settings(max_examples=200, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), n=st.integers(2, 25), overlap=st.sampled_from([0.0, 0.1, 0.37, 1.0, 5.0]),
       on_keys=st.booleans())
def test_splice_keeps_outside_takes_inside_blends_between(seed, n, overlap, on_keys):
    rng = np.random.default_rng(seed)
    knots = np.concatenate([[0.0], np.cumsum(rng.uniform(0.05, 1.0, n - 1))]) + rng.uniform(-2, 2)
    base = random_warp(rng, knots)
    if on_keys:
        i, j = sorted(rng.choice(n, 2, replace=False))
        a, b = knots[i], knots[j]
    else:
        a, b = np.sort(rng.uniform(knots[0], knots[-1], 2))
        if not b > a:
            return
    L, R = max(a - overlap, knots[0]), min(b + overlap, knots[-1])
    q = np.unique(np.concatenate([[L, R], knots[(knots > L) & (knots < R)]]))
    take = random_warp(rng, q)
    w = splice_warps(base, take, (a, b), overlap, knots)
    new = w.new
    np.testing.assert_array_equal(w.old, knots)
    assert np.all(np.diff(new) > 0)
    before = (knots <= L) if L < a else (knots < L)
    assert np.array_equal(new[before], base(knots[before]))  # exactly their current times
    # a knot at a seam without overlap starts the take there: its current time up to rounding
    np.testing.assert_allclose(new[knots == L], base(knots[knots == L]), atol=1e-12 * (1 + abs(new).max()))
    after = knots >= R
    if np.any(after):
        shift = new[after] - base(knots[after])
        np.testing.assert_allclose(shift, shift[0], atol=1e-12 * (1 + np.abs(new).max()))
    inside = (knots >= a) & (knots <= b)
    if inside.sum() >= 2:
        np.testing.assert_allclose(np.diff(new[inside]), np.diff(take(knots[inside])), rtol=1e-9, atol=1e-12)
    # in the overlaps every knot interval's slope lies between the base's and the take's
    slope = np.diff(new) / np.diff(knots)
    for k in range(n - 1):
        k0, k1 = knots[k], knots[k + 1]
        in_left = L <= k0 and k1 <= a
        in_right = b <= k0 and k1 <= R
        if in_left or in_right:
            lo, hi = smoothstep_bounds(base, take, k0, k1)
            assert lo - 1e-9 * hi <= slope[k] <= hi + 1e-9 * hi


def test_splice_with_hard_seams():
    knots = np.arange(0.0, 6.0)
    base = TimeWarp(knots, knots * 1.5)
    take = TimeWarp(knots[2:5], np.array([10.0, 13.0, 14.0]))
    w = splice_warps(base, take, (2.0, 4.0), 0.0, knots)
    np.testing.assert_allclose(w.new, [0, 1.5, 3.0, 6.0, 7.0, 8.5])


def test_splice_overlap_blends_smoothly():
    """One long interval of the base across the overlap: its slope is the mean of base and take (smoothstep's mean is 1/2)."""
    knots = np.array([0.0, 1.0, 2.0, 3.0, 4.0])
    base = TimeWarp(knots, knots.copy())
    take = TimeWarp(knots, knots * 3.0)
    w = splice_warps(base, take, (2.0, 3.0), 1.0, knots)
    np.testing.assert_allclose(np.diff(w.new), [1.0, 2.0, 3.0, 2.0])
    # a finer grid of knots inside the overlap shows the smoothstep rising
    fine = np.linspace(0, 4, 41)
    wf = splice_warps(TimeWarp(fine, fine.copy()), TimeWarp(fine, 3 * fine), (2.0, 3.0), 1.0, fine)
    s = wf.slopes()
    left = s[10:20]
    assert np.all(np.diff(left) > 0) and 1.0 < left[0] < 1.1 and 2.9 < left[-1] < 3.0
    np.testing.assert_allclose(s[:10], 1.0)
    np.testing.assert_allclose(s[20:30], 3.0)


def test_splice_clips_the_overlap_to_the_range():
    knots = np.arange(0.0, 5.0)
    base = TimeWarp(knots, knots.copy())
    take = TimeWarp(knots[:3], np.array([0.0, 2.0, 4.0]))
    w = splice_warps(base, take, (0.0, 1.0), 1.0, knots)  # no room before: the span starts at the first key
    assert w.new[0] == 0.0 and w.new[1] == 2.0
    np.testing.assert_allclose(np.diff(w.new)[2:], 1.0)


def test_splice_errors():
    knots = np.arange(0.0, 5.0)
    base = TimeWarp(knots, knots.copy())
    take = TimeWarp(np.array([1.0, 3.0]), np.array([0.0, 1.0]))
    with pytest.raises(RetimeError, match=r"must cover .*\[0\.5, 3\.5\]"):
        splice_warps(base, take, (1.0, 3.0), 0.5, knots)
    splice_warps(base, take, (1.0, 3.0), 0.0, knots)
    for span, msg in [((3.0, 1.0), "a < b"), ((1.0, 1.0), "a < b"), ((-1.0, 2.0), "inside the animation"),
                      ((1.0, 9.0), "inside the animation"), ((np.nan, 2.0), "finite"), (("x", 2), "expected")]:
        with pytest.raises(RetimeError, match=msg):
            splice_warps(base, take, span, 0.0, knots)
    for ov in (-0.1, np.nan, "a"):
        with pytest.raises(RetimeError, match="overlap"):
            splice_warps(base, take, (1.0, 3.0), ov, knots)
    with pytest.raises(RetimeError, match="knots"):
        splice_warps(base, take, (1.0, 3.0), 0.0, np.array([1.0]))


# --------------------------------------------------------------------------- on the bundled scene
@pytest.fixture(scope="module")
def bounce():
    scene = load_scene(ROOT / "recordings" / "bounce" / "bounce.gltf").scene
    anim = scene.animations[0]
    target = Target(scene.node_index("Ball"))
    vf = lambda w: make_view(scene, "front", w, W, H)  # noqa: E731
    motion = motion_path(scene, anim, target, vf, 4000)
    csv = np.loadtxt(ROOT / "recordings" / "bounce" / "bounce-performance.csv", delimiter=",", comments="#",
                     skiprows=2)
    return scene, anim, target, vf, motion, csv[:, 0], csv[:, 1:3]


def synthetic_take(scene, anim, target, view, knots, L, R, slope_of, rate=500.0):
    """The sub-path [L, R] traced at a chosen timing: slope_of(k0, k1) seconds of take per second of animation."""
    q = np.unique(np.concatenate([[L, R], knots[(knots > L) & (knots < R)]]))
    s = np.array([slope_of(k0, k1) for k0, k1 in zip(q[:-1], q[1:])])
    true = TimeWarp(q, np.concatenate([[0.0], np.cumsum(np.diff(q) * s)]))
    T = np.append(np.arange(0.0, true.new[-1], 1 / rate), true.new[-1])
    xy = view.project(scene.world_points(target, true.inverse()(T), anim))
    return T + 42.0, xy, true


@pytest.mark.parametrize("opts", [RetimeOptions(), RetimeOptions(method="minmax"), RetimeOptions(fps=24, snap=True)],
                         ids=["auto", "minmax", "snap"])
def test_whole_span_is_a_whole_retiming(bounce, opts):
    scene, anim, target, vf, motion, t, xy = bounce
    whole = retime_animation(scene, anim, target, Performance(t, xy), opts, view_factory=vf, motion=motion)
    part = retime_span(scene, anim, target, Performance(t, xy).retake((anim.start, anim.end), 0.0),
                       None, opts, view_factory=vf, motion=motion)
    assert [k.new for k in part.keys] == [k.new for k in whole.keys]
    assert np.array_equal(part.warp.new, whole.warp.new)
    assert part.span.i0 == 0 and part.span.i1 == len(motion.t) - 1
    assert part.offset == pytest.approx(whole.offset, abs=1e-12)
    # an identity base given explicitly, and a start time
    part2 = retime_span(scene, anim, target, Performance(t, xy).retake((0.0, 5.0), 0.7),
                        identity_warp(scene, anim, target), opts, view_factory=vf, motion=motion)
    assert [k.new for k in part2.keys] == [k.new for k in whole.keys]


def test_whole_span_with_a_start_time(bounce):
    scene, anim, target, vf, motion, t, xy = bounce
    opts = RetimeOptions(start=2.0)
    whole = retime_animation(scene, anim, target, Performance(t, xy), opts, view_factory=vf, motion=motion)
    part = retime_span(scene, anim, target, Performance(t, xy).retake((0.0, 5.0), 0.0),
                       None, opts, view_factory=vf, motion=motion)
    np.testing.assert_allclose([k.new for k in part.keys], [k.new for k in whole.keys], atol=1e-12)
    assert part.keys[0].new == pytest.approx(2.0, abs=1e-12)


@pytest.fixture(scope="module")
def current(bounce):
    """The scene retimed once to the bundled performance: the state a retake starts from."""
    scene, anim, target, vf, motion, t, xy = bounce
    return retime_animation(scene, anim, target, Performance(t, xy), view_factory=vf, motion=motion)


@pytest.mark.parametrize("span, overlap", [((1.5, 3.0), 0.5), ((1.0, 2.5), 0.0), ((0.0, 2.0), 0.5), ((3.5, 5.0), 1.0),
                                           ((2.0, 3.5), 0.3)])
def test_retake_twice_as_slow(bounce, current, span, overlap):
    scene, anim, target, vf, motion, _t, _xy = bounce
    base = current.warp
    knots = base.old
    a, b = span
    L, R = max(a - overlap, 0.0), min(b + overlap, 5.0)
    T, xy, _true = synthetic_take(scene, anim, target, motion.view, knots, L, R,
                                  lambda k0, k1: 2.0 if a <= k0 and k1 <= b else 1.2)
    res = retime_span(scene, anim, target, Performance(T, xy).retake(span, overlap),
                      base, view_factory=vf, motion=motion)
    new = res.warp.new
    np.testing.assert_array_equal(res.warp.old, knots)
    assert np.all(np.diff(new) > 0)
    # untouched before the overlap, shifted by one constant after it
    before = (knots <= L) if L < a else (knots < L)
    assert np.array_equal(new[before], base.new[before])
    np.testing.assert_allclose(new[knots == L], base.new[knots == L], atol=1e-12)
    after = knots >= R - 1e-12
    if np.any(after):
        shift = new[after] - base.new[after]
        np.testing.assert_allclose(shift, shift[0], atol=1e-12)
    # the span lasts as long as it was performed: twice its original length, interval by interval
    inside = (knots >= a) & (knots <= b)
    np.testing.assert_allclose(np.diff(new[inside]), 2.0 * np.diff(knots[inside]), rtol=0.02)
    assert new[inside][-1] - new[inside][0] == pytest.approx(2.0 * (b - a), rel=0.01)
    # the path did not move
    assert res.deviation["relative"] <= 1e-9
    # every key of every channel follows the warp, in order
    for ch in res.channels:
        assert np.all(np.diff(ch.curve.times) > 0)
    keys = {(k.channel, k.index): k.new for k in res.keys}
    assert len(keys) == sum(c.curve.n_keys for c in res.channels)
    # the result says where the sub-path is, and the correspondence indexes it
    sp = res.span
    assert (sp.a, sp.b) == (a, b) and sp.performed == pytest.approx((L, R))
    assert motion.t[sp.i0] == pytest.approx(L, abs=1e-3) and motion.t[sp.i1] == pytest.approx(R, abs=1e-3)
    assert res.correspondence.pairs[-1].motion == sp.i1 - sp.i0
    assert res.motion is motion
    rep = res.report()
    assert rep["span"]["motion_samples"] == [sp.i0, sp.i1]
    assert rep["correspondences"][0]["motion"]["time"] == motion.t[sp.i0]
    assert rep["correspondences"][-1]["motion"]["time"] == motion.t[sp.i1]
    assert any("partial retake" in n for n in res.notes)


@settings(max_examples=60, deadline=None)
@given(i=st.integers(0, 9), length=st.integers(1, 10), overlap=st.sampled_from([0.0, 0.25, 0.5, 1.5]),
       seed=st.integers(0, 2**32 - 1))
def test_retake_properties(bounce, current, i, length, overlap, seed):
    """Any span of keys, any overlap, any performed timing: the invariants hold.

    The take's correspondence is given exactly (a pair at every key of the
    performed sub-path, on the take sample nearest its true time), so this
    checks the splice, not how well a matcher recovers abrupt speed changes
    (that is the correspondence benchmarks' job).
    """
    from retime.correspondence import Correspondence, Pair
    from retime.features import FeatureKind

    scene, anim, target, vf, motion, _t, _xy = bounce
    knots = current.warp.old
    j = min(i + length, len(knots) - 1)
    a, b = knots[i], knots[j]
    L, R = max(a - overlap, knots[0]), min(b + overlap, knots[-1])
    rng = np.random.default_rng(seed)
    slopes = {}
    T, xy, true = synthetic_take(scene, anim, target, motion.view, knots, L, R,
                                 lambda k0, k1: slopes.setdefault((k0, k1), rng.uniform(0.4, 2.5)))
    sub, _i0 = span_motion(motion, L, R)
    pairs = [Pair(int(np.argmin(np.abs(sub.t - q))), int(np.argmin(np.abs(T - T[0] - true(q)))), int(FeatureKind.USER))
             for q in true.old]
    corr = Correspondence(pairs, "exact")
    res = retime_span(scene, anim, target, Performance(T, xy).retake((a, b), overlap),
                      current.warp, view_factory=vf, motion=motion, correspondence=corr)
    new, base = res.warp.new, current.warp.new
    assert np.all(np.diff(new) > 0)
    assert np.array_equal(new[knots < L], base[knots < L])
    after = knots > R
    if np.any(after):
        np.testing.assert_allclose(new[after] - base[after], (new[after] - base[after])[0], atol=1e-12)
    inside = (knots >= a) & (knots <= b)
    np.testing.assert_allclose(np.diff(new[inside]), np.diff(true(knots[inside])), rtol=0.05, atol=2e-3)
    assert res.deviation["relative"] <= 1e-9


def test_retake_blends_the_slopes_in_the_overlap(bounce):
    """Identity base, a take 3x slower everywhere: slopes go 1 -> between -> 3 -> between -> 1."""
    scene, anim, target, vf, motion, _t, _xy = bounce
    base = identity_warp(scene, anim, target)
    T, xy, _ = synthetic_take(scene, anim, target, motion.view, base.old, 1.0, 4.0, lambda k0, k1: 3.0)
    res = retime_span(scene, anim, target, Performance(T, xy).retake((2.0, 3.0), 1.0),
                      base, view_factory=vf, motion=motion)
    s = res.warp.slopes()  # knot intervals of 0.5 s
    np.testing.assert_allclose(s[:2], 1.0)
    assert 1.0 < s[2] < s[3] < 3.0 and 1.0 < s[7] < s[6] < 3.0
    np.testing.assert_allclose(s[4:6], 3.0, rtol=0.02)
    np.testing.assert_allclose(s[8:], 1.0)
    assert res.deviation["relative"] <= 1e-9


def test_retakes_chain(bounce, current):
    """A second retake starts from the first one's warp; what neither touched keeps the current timing."""
    scene, anim, target, vf, motion, _t, _xy = bounce
    knots = current.warp.old
    T1, xy1, _ = synthetic_take(scene, anim, target, motion.view, knots, 0.5, 2.0, lambda k0, k1: 0.5)
    r1 = retime_span(scene, anim, target, Performance(T1, xy1).retake((0.5, 2.0), 0.0),
                     current.warp, view_factory=vf, motion=motion)
    T2, xy2, _ = synthetic_take(scene, anim, target, motion.view, knots, 3.0, 4.5, lambda k0, k1: 1.5)
    r2 = retime_span(scene, anim, target, Performance(T2, xy2).retake((3.0, 4.5), 0.0),
                     r1.warp, view_factory=vf, motion=motion)
    n1, n2 = r1.warp.new, r2.warp.new
    assert np.array_equal(n2[knots < 3.0], n1[knots < 3.0])
    np.testing.assert_allclose(np.diff(n2[(knots >= 0.5) & (knots <= 2.0)]), 0.5 * 0.5, rtol=0.03)
    np.testing.assert_allclose(np.diff(n2[(knots >= 3.0) & (knots <= 4.5)]), 1.5 * 0.5, rtol=0.03)
    np.testing.assert_allclose(np.diff(n2[(knots >= 2.0) & (knots <= 3.0)]), np.diff(current.warp.new[(knots >= 2.0) & (knots <= 3.0)]), atol=1e-12)
    assert r2.deviation["relative"] <= 1e-9


def test_span_between_keys(bounce, current):
    """A span that does not start or end on a key still splices (the take's ends are extra knots of the take warp)."""
    scene, anim, target, vf, motion, _t, _xy = bounce
    knots = current.warp.old
    T, xy, _ = synthetic_take(scene, anim, target, motion.view, knots, 1.1, 3.9, lambda k0, k1: 1.0)
    res = retime_span(scene, anim, target, Performance(T, xy).retake((1.3, 3.7), 0.2),
                      current.warp, view_factory=vf, motion=motion)
    assert np.array_equal(res.warp.new[knots <= 1.1], current.warp.new[knots <= 1.1])
    np.testing.assert_allclose(np.diff(res.warp.new[(knots >= 1.5) & (knots <= 3.5)]), 0.5, rtol=0.02)
    assert res.deviation["relative"] <= 1e-9


def test_span_motion(bounce):
    _scene, _anim, _target, _vf, motion, _t, _xy = bounce
    sub, i0 = span_motion(motion, 1.5, 3.0)
    assert sub.t[0] == 1.5 and sub.t[-1] == 3.0 and sub.arc[0] == 0.0
    assert motion.t[i0] == 1.5
    assert np.array_equal(sub.t, motion.t[i0 : i0 + len(sub.t)])
    assert set(np.arange(1.5, 3.01, 0.5)) <= set(sub.t.tolist())
    np.testing.assert_allclose(sub.arc, motion.arc[i0 : i0 + len(sub.t)] - motion.arc[i0])
    sub2, j0 = span_motion(motion, 1.5004, 2.9996)  # nearest samples
    assert abs(sub2.t[0] - 1.5004) <= 0.5 * np.diff(motion.t).max() and j0 >= i0
    for a, b in [(3.0, 1.5), (-1.0, 2.0), (1.0, 6.0), (1.0, 1.0)]:
        with pytest.raises(RetimeError, match="span_motion"):
            span_motion(motion, a, b)


def test_retime_span_errors(bounce):
    scene, anim, target, vf, motion, t, xy = bounce
    for span, ov, msg in [((3.0, 1.0), 0.0, "a < b"), ((-1.0, 2.0), 0.0, r"inside the animation's keys, \[0, 5\]"),
                          ((1.0, 2.0), -1.0, "overlap"), ((1.0, 2.0), np.inf, "overlap"), ((1.0,), 0.0, "span")]:
        with pytest.raises(RetimeError, match=msg):
            retime_span(scene, anim, target, Performance(t, xy).retake(span, ov),
                        None, view_factory=vf, motion=motion)


def test_apply_warp_refuses_knots_off_the_keys(bounce):
    scene, anim, target, _vf, motion, _t, _xy = bounce
    ok = apply_warp(scene, anim, target, identity_warp(scene, anim, target), motion=motion)
    assert [k.new for k in ok.keys] == [k.old for k in ok.keys]
    assert ok.deviation["relative"] == 0.0
    with pytest.raises(RetimeError, match="0.25"):
        apply_warp(scene, anim, target, TimeWarp(np.array([0.0, 0.25, 5.0]), np.array([0.0, 1.0, 5.0])), motion=motion)
