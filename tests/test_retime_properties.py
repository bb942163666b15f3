"""Property tests of retiming: the path never changes, keys keep their order, a performed timing is recovered."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import HealthCheck, example, given, settings
from hypothesis import strategies as st
from scipy.spatial.distance import directed_hausdorff

from retime.camera import make_view
from retime.retime import RetimeOptions, retime_animation
from retime.performance import Performance
from tests.scenes import STYLES, bouncing_ball, random_scene, traced_exactly

W, H = 1280, 720


def view_factory(scene, spec="front"):
    return lambda world: make_view(scene, spec, world, W, H)


def random_performance(rng, n=None):
    """Any stroke at all: the path must stay the same whatever was performed."""
    n = n or int(rng.integers(20, 400))
    t = np.cumsum(rng.uniform(0.001, 0.03, n))
    xy = np.cumsum(rng.normal(size=(n, 2)) * 8, axis=0) + [W / 2, H / 2]
    return t, xy


def hausdorff(a, b):
    return max(directed_hausdorff(a, b)[0], directed_hausdorff(b, a)[0])


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    seed=st.integers(0, 2**32 - 1),
    style=st.sampled_from(STYLES),
    hierarchy=st.booleans(),
    off_centre=st.booleans(),
    shared=st.booleans(),
    view=st.sampled_from(["front", "side", "top"]),
)
# a stepped animation (a hold at either end) and a scribble whose dwells at the two ends ran into each other:
# refused, "too short for the holds at its ends"; they now meet half way (retime.anchors._split_holds)
@example(seed=7401106, style="step", hierarchy=False, off_centre=False, shared=False, view="front")
def test_path_unchanged_and_keys_increasing(seed, style, hierarchy, off_centre, shared, view):
    rng = np.random.default_rng(seed)
    scene, target = random_scene(rng, style, hierarchy=hierarchy, off_centre=off_centre, shared_times=shared)
    anim = scene.animations[0]
    t, xy = random_performance(rng)
    try:
        res = retime_animation(scene, anim, target, Performance(t, xy),
                               RetimeOptions(samples=800), view_factory=view_factory(scene, view))
    except Exception as exc:  # a path that does not move on screen is refused, nothing else
        assert "does not move" in str(exc), exc
        return
    # every curve: strictly increasing new key times, same key count
    for old, new in zip(scene.target_channels(target, anim), res.channels):
        assert new.curve.n_keys == old.curve.n_keys
        assert np.all(np.diff(new.curve.times) > 0)
    # dense samples of the old path and of the new one, Hausdorff distance relative to the path size
    ts = np.linspace(anim.start, anim.end, 3000)
    old_pts = scene.world_points(target, ts, anim)
    new_pts = res.scene.world_points(target, res.warp(ts), res.animation)
    size = np.linalg.norm(old_pts.max(0) - old_pts.min(0))
    assert hausdorff(old_pts, new_pts) <= 1e-9 * size
    assert res.deviation["relative"] <= 1e-9


@settings(max_examples=30, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), style=st.sampled_from(["linear", "auto", "hermite", "bezier2d"]),
       hierarchy=st.booleans(), shared=st.booleans())
# a take already moving fast at its first sample, where the path turns at once (the noiseless take's shake
# estimate at its 1 % cap, 11 px): the start was read 23 ms late, at a "rest" that made little progress along
# the way out while the pen ran across it
@example(seed=29, style="bezier2d", hierarchy=True, shared=True)
# the same path traced exactly, easing out of its start: the smoothing's bias where the path bends read as
# 0.6 px (2.5 px on seed 929) of shake, and the start 62 ms (55 ms) late, where the pen got that far from it
@example(seed=49, style="auto", hierarchy=True, shared=True)
@example(seed=929, style="auto", hierarchy=True, shared=True)
# a take that begins right on the path's start, whose path loops back past its start 0.39 s on: the match began
# where the take crossed the start's normal line again, 13 px on, and every key came out 265 ms early
@example(seed=13361, style="auto", hierarchy=True, shared=True)
# a path traced exactly, with a cusp where the smoothing's bias is not second order: a few samples there kept
# the mean square of what the bend correction leaves at a quarter of the residual's, so no correction, 2.6 px of
# shake, and a 78 ms "rest" at the start (every key 78-95 ms early)
@example(seed=13362, style="auto", hierarchy=True, shared=True)
# a path traced exactly whose slowest fifth bends too fast for the bend correction: 8.4 px of shake (the 1 % cap)
# and its end 38 ms early, at a "rest" that far from it; a take on the path does not stray from it (stray_level)
@example(seed=1, style="bezier2d", hierarchy=True, shared=False)
# a path traced exactly that eases into its end by a steady deceleration, not a minimum-jerk one: the stop's
# quintic fit put the end 163 ms early, where the pen was still 3.5 px from it at 46 px/s
@example(seed=1815, style="auto", hierarchy=False, shared=False)
# a path traced exactly whose take begins as the target moves, slowly (5-22 px/s, easing down and up again
# within 0.1 s): the start's onset read it as a rest 0.75 px across and put the start 39 ms late, every key with
# it; a rest shivers or stands still (retime.stops.shivers, still_from), a path traced exactly does neither
@example(seed=1815, style="auto", hierarchy=True, shared=True)
@example(seed=193841, style="auto", hierarchy=True, shared=True)
# the same start, read by the fit of the movement out of it (retime.stops.movement_stop), which assumes a rest
# before it: 32 ms late; a pen that neither shivers nor stands still within its rest radius shows no such rest
@example(seed=345, style="auto", hierarchy=True, shared=True)
# a path whose end is a hook (it runs 3.3 px past its end's place and comes back to it), traced exactly: the end
# was read where the pen first crossed the end's line, as a hand's overshoot is, 200 ms early; the path's own
# run past its point is no overshoot (retime.pen_rest.edge)
@example(seed=20046, style="auto", hierarchy=True, shared=False)
# a path that sets off at 110 px/s, stops 4.7 px on and turns back at once, traced exactly: the start's reading
# slid past that "glide" to the stop and timed the start 207 ms late; a pen running along the path from its
# start traces it, it does not glide onto it (retime.onsets.onset_by_speed)
@example(seed=1544, style="hermite", hierarchy=True, shared=True)
# a path that eases almost to a stop 0.85 px before its end and creeps the rest of the way (10 px/s for 0.1 s),
# traced exactly: the creep's velocity turns three times as the path curls, so the end's reading took it for a
# shivering rest and put the end 85 ms early; a pen running on along the path into its end is tracing it, not
# resting (retime.pen_rest.edge)
@example(seed=274962, style="auto", hierarchy=True, shared=False)
# a path that sets off at 14 px/s, stops 0.11 px on and turns back, then bends away, traced exactly: its velocity
# turned three times before the first movement's peak, which stops.shivers took for a resting hand, and the start
# was read 124 ms late; a pen on the path exactly turns where the path does (retime.stops.shows_rest)
@example(seed=17537, style="hermite", hierarchy=False, shared=False)
# the same with a hook of 0.013 px, finer than the path's 0.03 px steps: the pen strays 0.007 px from their chords
# there, which a test of a thousandth of a pixel took for a hand (start 300 ms late; stops.on_path)
@example(seed=196909, style="auto", hierarchy=True, shared=True)
# a path traced exactly out of a start where it already moves, at 11 px/s, and bends: the fit of the movement out of
# it read the bends' velocity turns as a rest's shiver (starts 126 and 130 ms late); judged on the raw take, which
# the normalisation onto the path does not move by hundredths of a pixel (retime.pen_rest.PenOnPath.exact)
@example(seed=184, style="auto", hierarchy=True, shared=False)
@example(seed=1958, style="auto", hierarchy=True, shared=False)
# a target that creeps out of its first key at 1 px/s for 0.1 s, traced exactly at 1 kHz: steps of a thousandth of a
# pixel, as fine as their second differences' noise, stood still, and the start was read 83 ms late; the path itself
# rests only where its positions repeat (retime.stops.shows_rest, retime.pen_rest.edge)
@example(seed=5731622, style="auto", hierarchy=False, shared=True)
def test_performed_timing_is_recovered(seed, style, hierarchy, shared):
    """A performance that is the projected path itself, played at a chosen timing, gives that timing back."""
    # the performer draws in the same view, framed on the same path
    scene, anim, target, T, xy, view, true = traced_exactly(seed, style, hierarchy=hierarchy, shared_times=shared)
    if np.ptp(xy, axis=0).max() < 1.0:
        return
    try:
        res = retime_animation(scene, anim, target, Performance(T, xy),
                               RetimeOptions(samples=4000, smoothing=0), view_factory=lambda w: view)
    except Exception as exc:
        assert "does not move" in str(exc)
        return
    got = {}
    for k in res.keys:
        got[k.old] = k.new
    dur = true.new[-1] - true.new[0]
    # keys are recovered to within 0.5% of the take (sampling at 1 kHz, features at sample resolution);
    # a key in a stretch where the target does not move on screen can sit anywhere in it
    moving = np.linalg.norm(np.diff(xy, axis=0), axis=1).sum() > 0
    assert moving
    errs = []
    for old_t, new_t in got.items():
        errs.append(abs(new_t - float(true(np.array([old_t]))[0])))
    assert np.median(errs) <= 0.005 * dur


def test_bouncing_ball_exact_recovery():
    scene, target = bouncing_ball()
    anim = scene.animations[0]
    c = anim.channels[0].curve
    truth = np.concatenate([[0.0], np.cumsum(np.sqrt(np.maximum(c.values[:-1, 1], c.values[1:, 1]) + 0.05) * 0.45)])
    from dataclasses import replace

    from retime.paths import motion_path
    from retime.scene import Animation

    perf = Animation("p", [replace(anim.channels[0], curve=c.retimed(truth)[0])])
    T = np.linspace(0, truth[-1], 2000)
    view = motion_path(scene, anim, target, view_factory(scene), 4000).view
    xy = view.project(scene.world_points(target, T, perf))
    res = retime_animation(scene, anim, target, Performance(T + 100.0, xy), view_factory=lambda w: view)
    new = np.array([k.new for k in res.keys])
    np.testing.assert_allclose(new, truth, atol=3 * (T[1] - T[0]))
    # min-max features: every contact and apex matched (the default method pairs densely instead)
    res_mm = retime_animation(scene, anim, target, Performance(T + 100.0, xy),
                              RetimeOptions(method="minmax"), view_factory=lambda w: view)
    np.testing.assert_allclose([k.new for k in res_mm.keys], truth, atol=3 * (T[1] - T[0]))
    assert len(res_mm.correspondence.pairs) == c.n_keys


def test_hold_lasts_as_long_as_the_dwell():
    """Two keys at the same place: the hold lasts as long as the performer waited there."""
    from retime.curves import Curve, Interp
    from retime.scene import Animation, Channel, Node, Scene, Target

    t = np.array([0.0, 1.0, 2.0, 3.0])
    v = np.array([[0, 0, 0], [2, 1, 0], [2, 1, 0], [4, 0, 0]], dtype=float)
    scene = Scene([Node("A")], [Animation("a", [Channel(0, "translation", Curve.from_keys(t, v, Interp.LINEAR))])])
    anim = scene.animations[0]
    from retime.paths import motion_path

    view = motion_path(scene, anim, Target(0), view_factory(scene), 2000).view
    # performance: move 0.4 s, wait 1.3 s, move 0.6 s
    seg1 = np.linspace(0, 0.4, 200)
    wait = np.linspace(0.4, 1.7, 300)[1:]
    seg2 = np.linspace(1.7, 2.3, 200)[1:]
    p0, p1, p2 = view.project(v[[0, 1, 3]])
    xy = np.vstack([
        p0 + (p1 - p0) * (seg1 / 0.4)[:, None],
        np.repeat(p1[None], wait.size, axis=0) + np.random.default_rng(1).normal(0, 0.5, (wait.size, 2)),
        p1 + (p2 - p1) * ((seg2 - 1.7) / 0.6)[:, None],
    ])
    T = np.concatenate([seg1, wait, seg2])
    res = retime_animation(scene, anim, Target(0), Performance(T, xy), view_factory=lambda w: view)
    new = np.array([k.new for k in res.keys])
    assert np.all(np.diff(new) > 0)
    assert new[2] - new[1] == pytest.approx(1.3, abs=0.08)
    assert new[1] == pytest.approx(0.4, abs=0.05)
    assert new[3] == pytest.approx(2.3, abs=1e-9)


def test_hold_without_dwell_keeps_keys_apart():
    from retime.curves import Curve, Interp
    from retime.scene import Animation, Channel, Node, Scene, Target

    t = np.array([0.0, 1.0, 2.0, 3.0])
    v = np.array([[0, 0, 0], [2, 1, 0], [2, 1, 0], [4, 0, 0]], dtype=float)
    scene = Scene([Node("A")], [Animation("a", [Channel(0, "translation", Curve.from_keys(t, v, Interp.LINEAR))])])
    anim = scene.animations[0]
    T = np.linspace(0, 1, 300)
    from retime.paths import motion_path

    view = motion_path(scene, anim, Target(0), view_factory(scene), 2000).view
    pts = scene.world_points(Target(0), np.concatenate([np.linspace(0, 1, 150), np.linspace(2, 3, 150)]), anim)
    res = retime_animation(scene, anim, Target(0), Performance(T, view.project(pts)), view_factory=lambda w: view)
    new = np.array([k.new for k in res.keys])
    assert np.all(np.diff(new) > 0)
    assert any("did not pause" in n for n in res.notes)


def test_snap_to_frames_keeps_order():
    scene, target = bouncing_ball()
    anim = scene.animations[0]
    rng = np.random.default_rng(3)
    t, xy = random_performance(rng, 300)
    res = retime_animation(scene, anim, target, Performance(t, xy),
                           RetimeOptions(fps=24, snap=True), view_factory=view_factory(scene))
    new = np.array([k.new for k in res.keys])
    np.testing.assert_allclose(new * 24, np.round(new * 24), atol=1e-9)
    assert np.all(np.diff(new) >= 1 / 24 - 1e-12)


def test_start_option_moves_the_first_key():
    scene, target = bouncing_ball()
    rng = np.random.default_rng(4)
    t, xy = random_performance(rng, 300)
    res = retime_animation(scene, scene.animations[0], target, Performance(t, xy),
                           RetimeOptions(start=2.5), view_factory=view_factory(scene))
    assert res.keys[0].new == pytest.approx(2.5)


def test_holds_at_the_ends_that_run_into_each_other_meet_half_way():
    from retime.anchors import Anchor, _split_holds
    from retime.errors import RetimeError

    notes: list[str] = []
    a, b = _split_holds(Anchor(0, 1, 0.0, 2.0, "hold"), Anchor(2, 3, 1.5, 3.0, "hold"), 0.1, notes)
    assert (a.T0, b.T1) == (0.0, 3.0) and abs(a.T1 - 1.7) < 1e-12 and abs(b.T0 - 1.8) < 1e-12 and notes
    a, b = _split_holds(Anchor(0, 1, 0.0, 2.0, "hold"), Anchor(3, 3, 2.05, 2.05, "end"), 0.1, [])
    assert abs(a.T1 - 1.95) < 1e-12 and b.T0 == 2.05  # (a plain end stays; the hold stops a gap short of it)
    with pytest.raises(RetimeError, match="too short for the holds"):
        _split_holds(Anchor(0, 1, 0.0, 0.2, "hold"), Anchor(2, 3, 0.1, 0.25, "hold"), 0.1, [])
