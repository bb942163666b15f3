"""Each failure class of the timing-fidelity issue, as a regression test whose truth is the performer model's.

The takes come from :mod:`capture.performer` through the benchmark's scene
generators (``benchmarks/fidelity_scenes.py``): a simulated hand traces
each path with a lag at the start, power-law speed, minimum-jerk moves,
dwells and hooks at reversals, tremor and drift, and reports exactly when
it passed every key.  Errors are in frames at 24 fps; the bounds are the
ones ``python benchmarks/bench_fidelity.py`` shows the default method
meeting, with some room, and well below what it gave before (noted per
test).
"""

from __future__ import annotations

import numpy as np
import pytest

from benchmarks.fidelity_scenes import FPS, all_scenes, make_take
from retime.retime import RetimeOptions, retime_animation
from retime.performance import Performance


def _errors(fs, preset: str, seed: int = 0, method: str = "auto") -> tuple[np.ndarray, object]:
    case = make_take(fs, preset, seed)
    take = case.take
    res = retime_animation(fs.scene, fs.animation, fs.target, Performance(take.t, take.xy[:, :2]),
                           RetimeOptions(method=method), view_factory=fs.view_factory(), measure=False)
    perf = np.asarray(res.warp(case.knots), dtype=np.float64) - res.offset
    return (perf - case.truth) * FPS, case


def _scenes(cls: str):
    return all_scenes((cls,))


def test_reaction_lag_at_the_start_is_not_the_first_key():
    # the pen sits at the start for ~0.15 s before moving: the first key is when it leaves
    # (was: the take's first sample, 3-6 frames early)
    fs = _scenes("letters")[0]
    err, case = _errors(fs, "careful")
    assert case.take.lag > 0.05
    assert abs(err[0]) <= 2.0


@pytest.mark.parametrize("preset", ["careful", "careful-jitterfree"])
def test_zero_tangent_turnarounds_land_on_the_turn(preset):
    # out and back with zero tangents at the reversals (was: up to 6 frames off)
    for fs in _scenes("turnaround"):
        err, _ = _errors(fs, preset)
        assert np.median(np.abs(err)) <= 0.25, fs.name
        assert np.max(np.abs(err)) <= 1.5, fs.name


def test_a_hold_is_timed_by_when_the_pen_comes_to_rest():
    # an ease into a hold: arrival from the pen's motion, not a distance radius (was: 11 frames early)
    for fs in _scenes("hold"):
        err, _ = _errors(fs, "careful")
        assert np.max(np.abs(err)) <= 4.0, (fs.name, err)


def test_400_key_bounce_keeps_every_key():
    # 200 bounces in one view (was: ~100 frames off on average with default options; the ends 3.3 frames
    # off while the coarse alignment's plainly wrong normalisation was kept)
    fs = _scenes("bounce400")[0]
    err, case = _errors(fs, "careful")
    assert case.knots.shape[0] >= 400
    assert np.mean(np.abs(err)) <= 0.25
    assert np.max(np.abs(err)) <= 1.0


def test_hand_drawn_strokes_follow_the_pen():
    # letters with real pauses at cusps and hooks at reversals (was: up to 4 frames p90, 6 worst)
    for fs in _scenes("letters"):
        err, _ = _errors(fs, "careful")
        assert np.median(np.abs(err)) <= 0.1, fs.name
        assert np.max(np.abs(err)) <= 2.0, fs.name


def test_the_paper_minmax_is_unchanged_by_following():
    # following the pen is the default's; the paper's method keeps its arc-length mapping
    fs = _scenes("turnaround")[0]
    case = make_take(fs, "careful", 0)
    take = case.take
    res = retime_animation(fs.scene, fs.animation, fs.target, Performance(take.t, take.xy[:, :2]),
                           RetimeOptions(method="minmax"), view_factory=fs.view_factory(), measure=False)
    assert not any(a.kind == "key" for a in res.anchors)


def test_a_30_hz_take_still_finds_where_the_pen_leaves_the_start():
    # a webcam wand delivers 30 samples a second: 0.1 s of rest is three samples (was: the lag kept, 3-6 frames)
    fs = _scenes("letters")[0]
    case = make_take(fs, "careful", 0, rate=30.0)
    take = case.take
    res = retime_animation(fs.scene, fs.animation, fs.target, Performance(take.t, take.xy[:, :2]),
                           RetimeOptions(), view_factory=fs.view_factory(), measure=False)
    err = (np.asarray(res.warp(case.knots)) - res.offset - case.truth) * FPS
    assert abs(err[0]) <= 1.0
    assert np.median(np.abs(err)) <= 0.25


@pytest.mark.parametrize("rate", [60.0, 200.0, 1000.0])
def test_an_ease_out_of_the_first_key_is_not_a_rest(rate):
    # the exact path traced at a new timing, easing out of its first key (zero tangent): the pen moves from
    # the first sample on, so the start stays there and no key shifts (the Blender bone sweep came out 1.1
    # frames early when this slow start was read as a reaction lag)
    from dataclasses import replace as _replace

    from retime.camera import make_view
    from retime.curves import Curve, Interp, TangentMode
    from retime.scene import Animation, Channel, Node, Scene, Target

    P = np.array([[0, 0, 0], [0.6, 0.4, 0], [4, 0, 0], [5, 1, 0]], float)
    old = np.array([0.0, 1.0, 2.0, 3.0])
    curve = Curve.from_keys(old, P, Interp.BEZIER, mode=np.array([1, 0, 0, 1]))
    scene = Scene(nodes=[Node("T")], animations=[Animation("a", [Channel(0, "translation", curve)])])
    anim = scene.animations[0]
    new = np.array([0.0, 2.0, 3.1, 3.9])
    perf = Animation("p", [_replace(anim.channels[0], curve=curve.retimed(new)[0])])
    t = np.append(np.arange(0.0, new[-1], 1.0 / rate), new[-1])
    view = make_view(scene, "front", scene.world_points(Target(0), np.linspace(0, 3, 400), anim), 1280, 720)
    xy = view.project(scene.world_points(Target(0), t, perf))
    res = retime_animation(scene, anim, Target(0), Performance(t, xy),
                           RetimeOptions(), view_factory=lambda w: view, measure=False)
    got = np.asarray(res.warp(old)) - res.offset
    assert res.anchors[0].T0 == pytest.approx(0.0, abs=1e-9)
    assert np.max(np.abs(got - new)) * FPS <= 0.25


def _by_name(name: str):
    return next(fs for fs in all_scenes() if fs.name == name)


@pytest.mark.parametrize("name", ["loops", "spiral"])
def test_a_loose_hand_comes_to_rest_at_the_end(name):
    # a sloppy performer's tremor turns its velocity 3-5 times in the 0.12 s it rests at the end: a rest,
    # though it creeps (was: not recognised, the end key at the take's last sample, 9.6 frames late)
    err, case = _errors(_by_name(name), "sloppy", 0)
    assert case.take.key_kind[-1] == "end"
    assert abs(err[-1]) <= 1.5, err[-1]


def test_a_final_hold_is_reached_when_the_pen_stops():
    # a head easing into its last pose: the pen rests from its arrival to the take's last sample; the
    # middle of the dwell radius is still the approach (was: 3.9 frames early, jitter-free)
    err, case = _errors(_by_name("head-fcurves-final-hold"), "careful-jitterfree", 0)
    q = list(case.take.key_kind).index("arrive")
    assert abs(err[q]) <= 0.5, err[q]


def test_baked_keys_start_and_end_where_the_pen_leaves_and_rests():
    # a key on every frame: the next key is a few pixels from the end, so the way into the rest is read
    # from a key further back (was: the end 9.6 frames late); a pen landing beside the start glides onto
    # it before it rests (was: no rest found, the start at the take's first sample, 8.4 frames early)
    err, _ = _errors(_by_name("baked-1000keys"), "sloppy", 1)
    assert abs(err[0]) <= 1.0, err[0]
    assert abs(err[-1]) <= 1.5, err[-1]


def test_a_still_dwell_at_a_turn_is_read_at_its_middle():
    # jitter-free takes dwelling at zero-tangent reversals: the pen is still at the very top, and the
    # run within the shake floor leaned to the side it left more slowly (was: 18 ms late)
    for fs in _scenes("turnaround"):
        err, case = _errors(fs, "careful-jitterfree")
        q = np.nonzero(np.asarray(case.take.key_kind) == "turn")[0]
        assert np.max(np.abs(err[q])) / FPS <= 0.008, (fs.name, err[q])


def test_a_take_drawn_in_place_is_not_rescaled_to_hide_its_looseness():
    # a sloppy corner take: a copy scaled 13.6 % up with 0.45 s and 0.8 s cut off fitted the path better
    # than the take as drawn, by less than the take's own wobble (was: start 4.8 and end 9.8 frames off)
    err, _ = _errors(_by_name("turn-corner"), "sloppy", 0)
    assert abs(err[0]) <= 1.0, err[0]
    assert np.max(np.abs(err)) <= 4.0, err


def test_a_still_pen_is_timed_where_it_first_moves_and_stops():
    # jitter-free takes: the pen is still during the lag and after arriving at a final hold, so where it
    # first moves and where it stops are read directly (was: 10-20 ms early at the start through the
    # speed's smoothing, and 17.6 ms early into the head's final hold through the approach's power fit)
    for name in ("head-fcurves-final-hold", "letter-m", "pendulum.gltf"):
        err, case = _errors(_by_name(name), "careful-jitterfree")
        assert abs(err[0]) / FPS <= 0.006, (name, err[0])
        kinds = list(case.take.key_kind)
        if "arrive" in kinds:
            assert abs(err[kinds.index("arrive")]) / FPS <= 0.006, (name, err)


def test_a_noiseless_slow_turn_is_read_at_its_tip_not_as_a_dwell():
    # a target that comes to rest at each key and turns back (a pendulum's extremes; the Blender bone of
    # tests/test_blender_bpy.py), traced exactly at 120 Hz with keys 1 13 25 37 49 moved to 1 16 24 40 49:
    # the pen lingers near each turn for longer than a clean tip's 25 ms without standing still (was: read
    # as a dwell, at the middle of the lingering, 0.33 frame early and 0.31 late)
    from retime.anchors import pen_frame
    from retime.correspondence import correspond
    from retime.follow import follow_keys
    from retime.paths import MotionPath, TimingPath, arc_length

    old, new = np.array([1, 13, 25, 37, 49.0]), np.array([1, 16, 24, 40, 49.0])
    pts = 20.0 * np.array([[0.0, 0.0], [1.0, 0.3], [-0.7, 0.45], [0.5, 0.05], [0.1, 0.0]]) + [320.0, 180.0]

    def at(frames, keys):  # straight segments, smoothstep in each: zero speed at every key
        k = np.clip(np.searchsorted(keys, frames, side="right") - 1, 0, len(keys) - 2)
        u = (frames - keys[k]) / (keys[k + 1] - keys[k])
        return pts[k] + (pts[k + 1] - pts[k]) * (u * u * (3 - 2 * u))[:, None]

    tm = np.unique(np.concatenate([np.linspace(1, 49, 4000), old])) / FPS
    scr = at(tm * FPS, old)
    motion = MotionPath(tm, np.column_stack([scr, np.zeros(len(tm))]), scr, arc_length(scr), None)
    tt = np.arange(0, 48 / FPS + 1e-9, 1 / 120.0)
    timing = TimingPath.from_arrays(tt, at(1 + tt * FPS, new), 1.5, "synthetic")
    corr = correspond("auto", motion, timing)
    X, level = pen_frame(motion, timing, corr)
    s_m, s_t = corr.dense
    keys = follow_keys(motion, timing, corr.transform(timing.smooth), np.searchsorted(motion.t, old[1:-1] / FPS),
                       np.asarray(s_m, float), np.maximum.accumulate(np.asarray(s_t, float)), raw=X, level=level)
    assert keys.kind == ["turn"] * 3
    assert np.max(np.abs(1 + keys.T * FPS - new[1:-1])) <= 0.05, 1 + keys.T * FPS


def test_an_abrupt_start_is_read_on_the_raw_samples_not_through_the_smoothing():
    # a key on every frame: the pen rests with its tremor, then is at 500 px/s within 20 ms; the speed's
    # 15 ms smoothing spreads that rise back and its power fit extrapolated the onset 30 ms early (was:
    # -0.74 frame); the minimum-jerk rise fitted to the raw progress finds it
    err, case = _errors(_by_name("baked-1000keys"), "careful", 0)
    assert case.take.key_kind[0] == "start"
    assert abs(err[0]) <= 0.3, err[0]
    # (was: +0.59 frame, late; 0.3 or less read on the raw samples; +0.46 read from the whole first movement,
    # retime.stops.movement_stop, which is better on most of the bench's starts and worse on this one)
    err, _ = _errors(_by_name("bounce-400keys"), "careful", 2)
    assert abs(err[0]) <= 0.5, err[0]


def test_a_slow_ease_into_a_hold_is_read_on_the_raw_samples():
    # the pen's last submovement into a hold is as slow as its tremor: the speed's rise over the resting
    # speed showed late (was: 2.69 frames late, careful)
    err, case = _errors(_by_name("ease-final-hold"), "careful", 0)
    q = list(case.take.key_kind).index("arrive")
    assert abs(err[q]) <= 1.5, err[q]


def test_refine_onset_finds_a_cubic_rise_in_noise():
    from retime.onsets import refine_onset

    rng = np.random.default_rng(3)
    t = np.arange(0.0, 0.6, 0.005)
    t0 = 0.2717
    g = 400.0 * np.maximum(t - t0, 0.0) ** 3 * 1e3 / 40.0
    X = np.column_stack([g + rng.normal(0, 0.15, t.shape), rng.normal(0, 0.15, t.shape)])
    # a first estimate 25 ms early (what a smoothed speed gives on an abrupt rise)
    got = refine_onset(t, X, np.array([1.0, 0.0]), t0 - 0.025, 0, t.shape[0] - 1, 0.15, 50.0)
    assert got is not None and abs(got - t0) <= 0.006, got
    # an arrival: the same rise backwards in time, searched from the rest at the end
    Xb = X[::-1].copy()
    tb = t[-1] - t[::-1]
    got = refine_onset(tb, Xb, np.array([1.0, 0.0]), tb[-1] - (t0 - 0.02), t.shape[0] - 1, 0, 0.15, 50.0)
    assert got is not None and abs(got - (tb[-1] - t0)) <= 0.006, got
    # no noise at all: nothing to refine (the direct reading is exact)
    assert refine_onset(t, np.column_stack([g, 0 * g]), np.array([1.0, 0.0]), t0, 0, t.shape[0] - 1, 0.0, 50.0) is None


@pytest.mark.parametrize("preset", ["careful", "sloppy"])
def test_a_corner_spread_over_baked_keys_is_turned_once_at_its_sharpest_key(preset):
    # a key on every frame: a corner spreads over several keys a pixel or less apart, each turning only a
    # little within the reach its neighbours leave, while the pen dwells once, at the corner's sharpest
    # point (was: the dwell read as passes, at its start; turn keys 0.83 frame median careful, 1.84 sloppy)
    err, case = _errors(_by_name("baked-1000keys"), preset, 0)
    q = np.nonzero(np.asarray(case.take.key_kind) == "turn")[0]
    assert q.size >= 5
    assert np.median(np.abs(err[q])) <= 0.3, err[q]


@pytest.mark.parametrize("preset", ["careful", "sloppy"])
def test_keys_beside_a_dense_corner_are_passed_on_the_way_in_and_out(preset):
    # baked keys a quarter of a pixel either side of a reversal: the pen dwells at the sharpest one and
    # passes the others before or after the dwell, never in it (was: the neighbour before the turn read in
    # the dwell, +4.8 frames sloppy; the turn given to the wrong key of two 0.25 px apart, -1.5 careful)
    err, case = _errors(_by_name("baked-1000keys"), preset, 0)
    kinds = np.asarray(case.take.key_kind)
    q = np.nonzero(kinds == "turn")[0]
    near = np.unique(np.clip(np.concatenate([q - 2, q - 1, q + 1, q + 2]), 0, kinds.shape[0] - 1))
    near = near[kinds[near] == "pass"]
    assert near.size >= 10
    assert np.max(np.abs(err[near])) <= (0.5 if preset == "careful" else 1.0), err[near]
    assert np.max(np.abs(err[q])) <= (0.5 if preset == "careful" else 1.0), err[q]


def test_a_dense_corner_is_turned_at_the_tip_of_an_overshoot_wider_than_the_shake():
    # a loose hand without tremor (a tablet driver's smoothing): it still runs 3 px past a corner over baked
    # keys and curls back, but its shake reads 0.8 px, and the dwell (every sample within three shakes of the
    # key) stopped where the overshoot left that radius; the furthest reach was then the window's edge, and the
    # closest approach on the way in timed the turn (was: every one of the 11 turns 1.7-4.1 frames early)
    err, case = _errors(_by_name("baked-1000keys"), "sloppy-steady", 0)
    q = np.nonzero(np.asarray(case.take.key_kind) == "turn")[0]
    assert q.size >= 10
    assert np.max(np.abs(err[q])) <= 0.5, err[q]


def test_a_pass_read_beyond_the_centre_of_a_tight_bend_is_timed_between_its_neighbours():
    # baked keys 1.6-2.2 px apart round a bend of radius 1.4-2.2 px; a loose hand's wobble takes the pen 4 px inside
    # it, where it lingers about the bend's centre of curvature: there the normal lines of the three keys in the bend
    # all meet, and their crossings came 0.74, 1.52 and 2.29 frames early (the running maximum held two of them at the
    # key before).  Read that far inside, they are timed by arc length between the keys read either side of them
    err, case = _errors(_by_name("baked-1000keys"), "sloppy-steady", 2)
    assert set(np.asarray(case.take.key_kind)[48:55]) == {"pass"}
    assert np.max(np.abs(err[48:55])) <= 0.6, err[48:55]


def test_bend_passes_times_only_a_pass_read_beyond_its_bend_centre():
    from retime.follow_bends import bend_passes

    # five keys 1 px apart round a quarter circle of radius 3 px (centre at the origin), each turning by 1/3 rad
    ang = np.pi / 2 + np.arange(5) / 3.0
    P = 3.0 * np.column_stack([np.cos(ang), np.sin(ang)])
    s_ext = np.concatenate([[0.0], 1.0 + np.arange(5.0), [6.0]])
    tang = np.column_stack([-np.sin(ang), np.cos(ang)])
    t_in = np.array([[np.cos(a + np.pi / 2 - 1 / 6), np.sin(a + np.pi / 2 - 1 / 6)] for a in ang])
    t_out = np.array([[np.cos(a + np.pi / 2 + 1 / 6), np.sin(a + np.pi / 2 + 1 / 6)] for a in ang])
    assert np.allclose(np.sum(tang * t_in, axis=1), np.cos(1 / 6))
    reach = np.full(5, 0.5)  # (radius 0.5 / (1/3) = 1.5 px)
    t = np.linspace(0.0, 1.0, 101)
    aligned = np.zeros((101, 2))
    aligned[:50] = P[1]  # the pen on key 1's point until 0.5 s ...
    aligned[50:] = 0.2 * P[2]  # ... then beside the bend's centre (2.4 px inside key 2, more than its 1.5 px radius)
    T = np.array([0.1, 0.2, 0.9, 0.4, 0.5])
    yes = np.ones(5, dtype=bool)
    done = bend_passes(T, yes, yes, yes, aligned, t, P, s_ext, t_in, t_out, reach, 10.0)
    assert done.tolist() == [False, False, True, False, False]
    assert T[2] == pytest.approx(0.3)  # (half way along the arc between keys 1 and 3)
    # a neighbour that is a turn (its reading the middle of a dwell) times nothing
    T = np.array([0.1, 0.2, 0.9, 0.4, 0.5])
    done = bend_passes(T, np.array([True, True, True, False, True]), yes, yes, aligned, t, P, s_ext, t_in, t_out,
                       reach, 10.0)
    assert not done.any() and T[2] == 0.9
    # keys further apart than the hand's corner scale are left to their crossings
    T = np.array([0.1, 0.2, 0.9, 0.4, 0.5])
    assert not bend_passes(T, yes, yes, yes, aligned, t, P, s_ext, t_in, t_out, reach, 0.9).any()


def test_a_pass_beside_a_dense_corner_is_read_on_its_side_of_the_turn():
    # a loose hand lingers 0.6 s within a few pixels of a reversal over baked keys, and the coarse map runs
    # 0.35 s late there: the key three before the turn is crossed again on the way out, nearer where the map
    # expects it.  Read on its own side of the corner's turn, it keeps the way in (was: +13.9 frames, and the
    # running maximum carried it to the five keys after, +2 to +12.6)
    err, case = _errors(_by_name("baked-1000keys"), "sloppy", 5)
    kinds = np.asarray(case.take.key_kind)
    assert kinds[573] == "turn" and set(kinds[566:573]) == {"pass"}
    assert np.max(np.abs(err[560:581])) <= 1.0, err[560:581]


@pytest.mark.parametrize("name", ["letter-brace", "ease-final-hold", "two-keys.json", "bounce.gltf"])
def test_a_mouse_that_reports_only_when_it_moves_still_shows_its_stops(name):
    # a careful hand on a mouse (whole pixels, reported only when they change): a pen held still sends nothing,
    # so the rest after the end, a hold and the reaction lag are gaps.  Read as a still pen, then a step (was:
    # the pen crept across each gap, the end 6 frames late on every scene with a rest after it, a hold's
    # arrival 3.7)
    fs = _by_name(name)
    for seed in (0, 1):
        err, case = _errors(fs, "mouse", seed)
        kinds = np.asarray(case.take.key_kind)
        stops = np.isin(kinds, ["start", "end", "arrive", "leave"])
        assert stops.any()
        assert np.max(np.abs(err[stops])) <= 1.0, (seed, kinds[stops], err[stops])
        assert np.median(np.abs(err)) <= 0.25, (seed, err)


def test_a_mouse_settling_a_pixel_back_at_the_end_has_arrived_already():
    # the path ends between two pixels; the pen runs one pixel past and settles back a pixel well into the rest.
    # The shake measured on such a fast, rounded take is several pixels, and a whole-pixel step into the rest
    # passed for "still without noise" against it, so the settle-back was read as the arrival (was: 3.1 frames
    # late on every seed); the step is now judged in pixels, not against the shake
    for seed in (0, 2):
        err, case = _errors(_by_name("pendulum-retrace"), "mouse", seed)
        assert case.take.key_kind[-1] == "end"
        assert abs(err[-1]) <= 1.0, (seed, err[-1])


def test_a_mouse_leaves_a_hold_when_it_moves_off_it():
    # a mouse at rest sits a pixel nearer or further from the hold's point; the fit's closest approach fell at the
    # far end of the hold and every window failed its run-past check (was: the leave 1.0-1.3 frames late on every
    # seed); with whole-pixel positions the pen comes closest where it first comes within a pixel of its closest
    for seed in (0, 1, 2):
        err, case = _errors(_by_name("mid-hold"), "mouse", seed)
        q = np.asarray(case.take.key_kind) == "leave"
        assert q.sum() == 1
        assert np.max(np.abs(err[q])) <= 0.4, (seed, err[q])


@pytest.mark.parametrize("name", ["turn-shuttle", "letter-m", "turn-cubicspline"])
def test_a_mouse_turning_slowly_turns_at_the_middle_of_its_last_pixel(name):
    # a mouse slowing into a turn reports its last pixels far apart: a straight line between the reports put the
    # pen's arrival early and, once the pause at the tip was filled as still, the turn 0.5 frame early on every
    # scene; each pixel held until the next report, the turn is read where the pen turned
    err, case = _errors(_by_name(name), "mouse", 0)
    q = np.asarray(case.take.key_kind) == "turn"
    assert q.any()
    assert np.median(np.abs(err[q])) <= 0.2, err[q]
    assert abs(float(np.median(err[q]))) <= 0.15, err[q]


def test_a_path_that_curls_into_its_end_still_shows_where_the_pen_arrives():
    # a way into the end shorter than a loose hand's fit range (six shakes, 10 px), the pen coming in across
    # the path's last direction: rest_edge reads the arrival up to most of how far along it the pen gets
    # (was: none found, and the end put at the take's last sample, 9.6 frames late on the bundled two-key
    # scene, which now reads its end from the whole movement, retime.stops.movement_stop)
    from retime.stops import rest_edge

    t = np.arange(0, 1.6, 0.005)
    t1 = 1.2
    g = np.minimum(9.8, 9.8 * (np.maximum(t1 - t, 0) / 0.25) ** 3)
    across = np.where(t < t1 - 0.25, 120.0 * (t1 - 0.25 - t), 0.0)
    X = np.column_stack([g, across]) + np.random.default_rng(3).normal(0, 0.3, (t.size, 2))
    e = rest_edge(t, X, np.array([1.0, 0.0]), t.size - 1, int(np.searchsorted(t, 0.5)), 83.0, 1.7, strict=True)
    assert e is not None and abs(e - t1) < 0.15, e


@pytest.mark.parametrize("preset", ["careful", "sloppy"])
def test_an_end_is_read_from_the_whole_movement_into_it(preset):
    # a loose hand shakes and runs past the end, so the last few pixels show nothing; the movement from the
    # last key, fitted as a minimum-jerk tail, does (was: turn-corner sloppy -2.9 and -2.5 frames, careful 0.65)
    fs = _by_name("turn-corner")
    for seed in range(3):
        err, case = _errors(fs, preset, seed)
        assert case.take.key_kind[-1] == "end"
        assert abs(err[-1]) <= (0.3 if preset == "careful" else 0.6), (seed, err[-1])


@pytest.mark.parametrize("preset", ["careful", "sloppy"])
def test_an_ease_into_a_final_hold_arrives_where_the_movement_ends(preset):
    # the ease's last hundred milliseconds cover a fraction of a pixel: the arrival comes from the whole move
    # from the last key (was: careful +1.25 frames seed 0, sloppy -3.97 seed 2 and -3.12 seed 0)
    fs = _by_name("ease-final-hold")
    for seed in range(3):
        err, case = _errors(fs, preset, seed)
        q = int(np.nonzero(np.asarray(case.take.key_kind) == "arrive")[0][0])
        assert abs(err[q]) <= (0.4 if preset == "careful" else 2.0), (seed, err[q])


def test_a_start_and_a_hold_are_left_where_the_movement_begins():
    # the same fit reversed in time, for departures (was: bounce.gltf careful seed 1 start -0.68 frames,
    # mid-hold careful seed 1 leave +0.53)
    err, _ = _errors(_by_name("bounce.gltf"), "careful", 1)
    assert abs(err[0]) <= 0.25, err[0]
    err, case = _errors(_by_name("mid-hold"), "careful", 1)
    q = int(np.nonzero(np.asarray(case.take.key_kind) == "leave")[0][0])
    assert abs(err[q]) <= 0.25, err[q]


def test_a_hold_on_a_curve_is_reached_and_left_without_the_power_laws_bias():
    # the movement fits measure the pen in the two-thirds power law's coordinate; with the law's floor at a
    # radius of one path size instead of the performer's two, the coordinate slowed the hand in curves more
    # than the hand slows, and every stop on a curve read early into and late out of it (was: mid-hold careful
    # arrivals -0.11 to -0.22 frame and leaves +0.09 to +0.19 on every seed 0-8; two-keys.json careful seed 5,
    # the end of one curved movement, -0.72)
    for seed in (0, 1, 2):
        err, case = _errors(_by_name("mid-hold"), "careful", seed)
        kinds = np.asarray(case.take.key_kind)
        q = (kinds == "arrive") | (kinds == "leave")
        assert q.sum() == 2
        assert np.max(np.abs(err[q])) <= 0.08, (seed, err[q])
    err, case = _errors(_by_name("two-keys.json"), "careful", 5)
    assert case.take.key_kind[-1] == "end"
    assert abs(err[-1]) <= 0.5, err[-1]


def test_a_pen_that_lands_beside_the_start_and_waits_still_shows_when_it_leaves():
    # bounce-400keys, sloppy, seed 3 (one of the seeds the bench does not run): a 0.52 s lag after a 3 px
    # glide onto the start; the speed shows no onset and the whole first movement no clean rest, so the
    # distance from the rest reads it (was: none found, the start at the take's first sample, -12.4 frames)
    err, case = _errors(_by_name("bounce-400keys"), "sloppy", 3)
    assert case.take.lag > 0.4
    assert abs(err[0]) <= 1.0, err[0]


def test_a_reading_out_of_order_is_left_to_its_neighbours_not_carried_forward():
    # a key read on another pass of its line, 0.26 s on (a slow, jittery hover over the same spot), used to
    # lift the five keys after it to its time through the running maximum; the order along the take decides
    from retime.follow import in_order, out_of_order

    T = np.array([0.10, 0.20, 0.30, 0.92, 0.35, 0.40, 0.45, 0.50, 0.55])
    assert in_order(T).tolist() == [True, True, True, False, True, True, True, True, True]
    assert out_of_order(T, 0.05).tolist() == [False, False, False, True] + [False] * 5
    # a reading a few milliseconds out of order (shake over baked keys) stays with the running maximum
    assert not out_of_order(np.array([0.10, 0.20, 0.215, 0.21, 0.30]), 0.05).any()
    # a reading far too early is dropped too
    assert out_of_order(np.array([0.10, 0.20, 0.02, 0.30, 0.40]), 0.05).tolist() == [False, False, True, False, False]


def _real(stroke):
    from benchmarks.real_strokes import make_case

    case = make_case(stroke)
    res = retime_animation(case.scene, case.animation, case.target, Performance(case.take.t, case.take.xy),
                           RetimeOptions(method="auto"), view_factory=case.view_factory(), measure=False)
    return (np.asarray(res.warp(case.knots), dtype=np.float64) - res.offset - case.truth) * FPS, case


def _hover() -> tuple[np.ndarray, object]:
    """:func:`_real` of the real PenPartner capture's slow, shaky hover stroke (the longer of its two)."""
    from benchmarks.real_strokes import all_strokes

    return _real([s for s in all_strokes(("penpartner-pen",)) if s.t.shape[0] > 400][0])


def test_real_mouse_strokes_start_when_the_mouse_first_moves_after_a_hesitation():
    # real Omniglot strokes (a browser's mouse events) whose writer held still for more than 0.3 s after the
    # press: no events at all until the first move.  Read as a still pen (was: the take crept across the gap,
    # starts 5.4 frames off in the median, 12.3 at worst; truth: one report interval before the first move)
    from benchmarks.real_strokes import all_strokes

    strokes = [s for s in all_strokes(("omniglot-mouse",)) if s.t[1] - s.t[0] > 0.3]
    assert len(strokes) >= 10
    err = np.array([_real(s)[0][0] for s in strokes])
    assert np.median(np.abs(err)) <= 1.5, err
    assert np.max(np.abs(err)) <= 6.5, err


def test_a_real_slow_hover_stroke_keeps_its_keys_in_order():
    # the real PenPartner capture's slow, shaky hover stroke (67 keys 0.3 s apart): two motion-path samples a
    # femtosecond apart at a key read as a hold and were matched to a dwell 0.7 s off, and a key read on another
    # pass of its line lifted five keys after it (was: 13 keys up to 16 frames early; 6.3 after the first fix, 4.1
    # while the running maximum still went through the dropped reading)
    err, case = _hover()
    inner = np.isin(case.kinds, ["pass", "corner"]) & ~case.revisited
    assert inner.sum() >= 40
    assert np.max(np.abs(err[inner])) <= 3.6, err[inner]
    assert np.median(np.abs(err[inner])) <= 0.3
    # the keys after a reading dropped for its order keep their own readings (the running maximum passes it by)
    assert np.percentile(np.abs(err[inner]), 90) <= 1.5


def test_a_real_pen_flick_the_smoothing_cuts_is_timed_on_the_raw_take():
    # the PenPartner hover stroke flicks up to a point and back within a few samples (key 26): the smoothed take
    # misses the point by 33 px and crossed its line 0.14 s later, on the way back; the raw take goes through it
    # (was: 3.26 frames late, and the turn after it dropped for its order)
    err, case = _hover()
    assert case.kinds[26] == "corner" and not case.revisited[26]
    assert abs(err[26]) <= 0.5, err[26]
    inner = np.isin(case.kinds, ["pass", "corner"]) & ~case.revisited
    assert np.percentile(np.abs(err[inner]), 90) <= 1.0


def test_a_real_pen_turn_is_not_read_at_the_edge_of_its_window():
    # the PenPartner strokes: where the path turns on a sub-shake wiggle of its own (a Bezier through the sensor's
    # noise), the direction into the turn can point where the pen never turns; its furthest reach that way was the
    # last sample of the turn's window (stroke 0, key 9: 22 px from the point, 2.17 frames late, and key 10 after
    # it dropped for its order, 1.50 late) or the first (stroke 1, key 37: 0.77 early).  The pen reached as far
    # just outside the window, so it did not turn there: its closest approach to the point times the key
    from benchmarks.real_strokes import all_strokes

    short, long_ = sorted(all_strokes(("penpartner-pen",)), key=lambda s: s.t.shape[0])
    err, case = _real(short)
    assert list(case.kinds[9:11]) == ["corner", "corner"] and not case.revisited[9:11].any()
    assert np.all(np.abs(err[9:11]) <= 0.25), err[9:11]
    err, case = _real(long_)
    assert case.kinds[37] == "corner" and not case.revisited[37]
    assert abs(err[37]) <= 0.25, err[37]


def test_a_real_pen_flick_that_touches_a_key_and_turns_back_is_timed_where_it_turned():
    # the PenPartner hover stroke darts to a key's point and back on the same side of the key's line (keys 1 and
    # 35: a V of the sensor's noise whose tip is the point): the raw take never crosses the line near the point,
    # and the smoothed take crossed it 14-41 px away (was: key 1 0.95 frame early, key 35 1.40 late)
    err, case = _hover()
    assert case.kinds[1] == case.kinds[35] == "corner" and not case.revisited[[1, 35]].any()
    assert abs(err[1]) <= 0.25 and abs(err[35]) <= 0.25, (err[1], err[35])


def test_raw_passes_takes_a_touch_only_where_the_smoothing_moved_it():
    from retime.follow_raw import raw_passes, turn_backs

    assert turn_backs(np.array([0.0, 1.0, 2.0, 1.0, 1.0, 3.0])).tolist() == [2, 3, 4]  # (a flat bottom: both)
    assert turn_backs(np.array([0.0, 1.0, 1.0, 2.0, 2.0, 1.0])).tolist() == [3, 4]  # (a pause on the way is no turn)
    t = np.linspace(0.0, 1.0, 101)
    x = 100.0 * t
    y = 30.0 - 19.8 * np.exp(-(((t - 0.5) / 0.01) ** 2))  # a dart down to (50, 10.2) and back
    raw = np.column_stack([x, y])
    P, d = np.array([[50.0, 10.0]]), np.array([[0.0, -1.0]])  # the key's line: y = 10, never reached
    lo, hi = np.zeros(1, dtype=np.int64), np.full(1, 100, dtype=np.int64)
    smooth = np.column_stack([x, np.full(101, 25.0)])  # (the smoothing cut the dart)
    T, dist = np.array([0.7]), np.array([15.0])
    raw_passes(T, dist, np.array([True]), raw, t, lo, hi, P, d, d, 1.0, smooth=smooth)
    assert T[0] == pytest.approx(0.5) and dist[0] == pytest.approx(0.2)
    T, dist = np.array([0.7]), np.array([15.0])
    raw_passes(T, dist, np.array([True]), raw, t, lo, hi, P, d, d, 1.0, smooth=raw + 0.3)  # (a wobble: kept)
    assert T[0] == 0.7 and dist[0] == 15.0


def test_a_real_pen_pass_beside_a_turn_is_read_on_its_side_of_the_turn():
    # the PenPartner hover stroke turns at key 38 and passes key 39 4 px further on, inside its shake: the smoothed
    # take crossed key 39's line only before the turn (24 ms before the turn's reading), and the running maximum
    # then tied it to the turn (was: 1.24 frames late, mapped by arc length once the tie was dropped); the raw take
    # crosses it, after the turn, within half a shake of the point.  Key 52, a pass before the turn at key 53, was
    # read on the smoothed take after that turn and lifted it through the running maximum (was: 52 1.76 frames
    # late, 53 0.89); the raw take reaches 52's point and turns back before the turn, nowhere crossing near it
    err, case = _hover()
    assert case.kinds[39] == case.kinds[53] == "corner" and not case.revisited[[39, 53]].any()
    assert abs(err[39]) <= 0.5 and abs(err[53]) <= 0.5 and abs(err[52]) <= 0.5, (err[39], err[52], err[53])


def test_sided_passes_reads_a_pass_again_only_on_its_side_of_a_turn():
    from retime.follow_raw import sided_passes

    t = np.linspace(0.0, 1.0, 101)
    smooth = np.column_stack([np.full(101, 50.0), 100.0 * t])  # up the line x = 50 ...
    raw = smooth + np.column_stack([np.zeros(101), 3.0 * np.sin(2 * np.pi * 4 * t)])  # ... with a wobble
    P = np.array([[50.0, 20.0], [50.0, 40.0], [50.0, 60.0]])  # a pass, a turn, a pass
    d = np.array([[0.0, 1.0]] * 3)
    lo, hi = np.zeros(3, dtype=np.int64), np.full(3, 100, dtype=np.int64)
    T, dist = np.array([0.45, 0.40, 0.55]), np.array([0.0, 0.0, 0.0])
    sided_passes(T, dist, np.array([False, True, False]), smooth, raw, t, lo, hi, P, d, d, 1.0)
    # the first pass was read after the turn: the smoothed take's crossing before it times it; the last is in order
    assert T[0] == pytest.approx(0.2) and T[1] == 0.40 and T[2] == 0.55
    T = np.array([0.45, 0.10, 0.55])  # (no crossing of the first key's line before 0.10: the reading stays)
    sided_passes(T, dist, np.array([False, True, False]), smooth, raw, t, lo, hi, P, d, d, 1.0)
    assert T[0] == 0.45


def test_a_real_pen_dwell_that_fills_a_turns_window_leaves_the_turn_to_the_coarse_map():
    # the PenPartner hover stroke dwells 0.2 s within 4 px of keys 46 and 47, which share a point (the path makes a
    # loop smaller than the pen's shake between them): over every sample of key 46's window and just outside it the
    # pen stays within the shake of its furthest reach into the turn, and the middle of that run was the middle of
    # the window, cut short by key 47 at the same place (was: 3.24 frames early, the stroke's worst inner key)
    err, case = _hover()
    assert case.kinds[46] == "corner" and not case.revisited[46]
    assert abs(err[46]) <= 1.0, err[46]
    inner = np.isin(case.kinds, ["pass", "corner"]) & ~case.revisited
    assert np.max(np.abs(err[inner])) <= 1.0, np.max(np.abs(err[inner]))


def test_raw_passes_reads_a_pass_again_only_where_the_raw_take_reaches_the_point():
    from retime.follow_raw import raw_passes

    t = np.linspace(0.0, 1.0, 101)
    raw = np.column_stack([100.0 * t, 10.0 * np.exp(-(((t - 0.5) / 0.01) ** 2))])  # a flick up to (50, 10)
    P = np.array([[50.0, 10.0], [50.0, 10.0], [50.0, 30.0]])
    d = np.array([[1.0, 0.0]] * 3)
    lo, hi = np.zeros(3, dtype=np.int64), np.full(3, 100, dtype=np.int64)
    T, dist = np.array([0.52, 0.52, 0.52]), np.array([6.0, 6.0, 26.0])
    raw_passes(T, dist, np.array([True, False, True]), raw, t, lo, hi, P, d, d, 1.0)
    assert T[0] == pytest.approx(0.5, abs=1e-9) and dist[0] == pytest.approx(0.0, abs=1e-6)
    assert T[1] == 0.52 and dist[1] == 6.0  # (a turn is read on the raw take already)
    assert T[2] == 0.52 and dist[2] == 26.0  # (the raw take misses that point too: the smoothed reading stays)
    T, dist = np.array([0.52]), np.array([0.9])
    raw_passes(T, dist, np.array([True]), raw, t, lo[:1], hi[:1], P[:1], d[:1], d[:1], 1.0)
    assert T[0] == 0.52  # (the smoothed take passes within the shake: kept)


@pytest.mark.parametrize("name,seed,limit", [("two-keys.json", 8, 0.75), ("turn-corner", 8, 0.5),
                                             ("turn-cubicspline", 1, 0.2)])
def test_an_end_is_read_where_the_pen_rests_beside_it(name, seed, limit):
    # a loose hand that comes to rest a few pixels past the path's end (two-keys seed 8: 6 px past it, under a
    # normalisation of scale 0.993) or short of it (turn-corner seed 8: 9 px short): every window of the movement fit
    # failed its run-past check and the distance reading took over (was: -4.42, +1.02 and +0.42 frames)
    fs = next(s for s in all_scenes() if s.name == name)
    err, _ = _errors(fs, "sloppy", seed)
    assert abs(err[-1]) <= limit, err[-1]


def test_a_mouse_leaving_the_start_of_baked_keys_is_read_from_the_whole_movement():
    # a mouse over a key on every frame: the first key a pixel or two from the start gave the movement fit no way to
    # fit, and the reading on the speed, which a mouse shows as whole-pixel steps, left 0.7-0.9 frame early on every
    # seed; the fit now runs to the first key 2 % of the path's size away
    fs = next(s for s in all_scenes() if s.name == "baked-1000keys")
    for seed in range(2):
        err, case = _errors(fs, "mouse", seed)
        assert case.take.key_kind[0] == "start"
        assert abs(err[0]) <= 0.25, (seed, err[0])


def test_a_mouse_stepping_into_its_rest_at_the_end_of_baked_keys_arrived_at_its_first_report():
    # a mouse over a key on every frame keeps its speed to the last pixel and steps into the rest: the distance
    # reading (the movement fit has no way to fit from a key a pixel away) ran into the rest and was held where its
    # search began (was: 1.94 frames late on seed 1, late on every seed 0-8; now the device's first report there)
    fs = next(s for s in all_scenes() if s.name == "baked-1000keys")
    for seed in range(3):
        err, case = _errors(fs, "mouse", seed)
        assert case.take.key_kind[-1] == "end"
        assert abs(err[-1]) <= 0.3, (seed, err[-1])


@pytest.mark.parametrize("name,limit", [("turn-corner", 0.5), ("turn-shuttle", 0.5), ("two-keys.json", 1.0)])
def test_a_short_first_move_out_of_the_start_before_a_hesitation_times_the_start(name, limit):
    # sloppy seed 14: the pen leaves the start in a short move (its speed half the stroke's), hesitates, and then
    # makes the stroke; one minimum-jerk fit over both moves put the start 0.1-0.17 s early, in the rest
    # (was: -4.15, -2.32 and -3.68 frames); the short move is now fitted by itself, as a slower one before it
    fs = next(s for s in all_scenes() if s.name == name)
    err, case = _errors(fs, "sloppy", 14)
    assert case.take.hesitations.shape[0] >= 1
    assert abs(err[0]) <= limit, err[0]


def test_a_hesitation_on_the_way_out_of_the_start_leaves_the_start_where_the_pen_did():
    # letter-ell seed 3: the pen slows to 43 % of its speed 0.3 s after leaving, then moves on; the fit over 75-95 %
    # of the way took the hesitation in and left 0.74 frame late (careful; 0.68 sloppy, 0.65 mouse)
    fs = next(s for s in all_scenes() if s.name == "letter-ell")
    for preset in ("careful", "mouse"):
        err, case = _errors(fs, preset, 3)
        assert case.take.key_kind[0] == "start" and case.take.hesitations.shape[0] >= 1
        assert abs(err[0]) <= 0.25, (preset, err[0])


def test_after_hesitation_finds_two_movements_and_not_one():
    from retime.stops import _after_hesitation

    t = np.linspace(0.0, 1.0, 201)
    s = lambda x: 10 * x ** 3 - 15 * x ** 4 + 6 * x ** 5  # noqa: E731  (a minimum-jerk movement, 0 -> 1)
    one = 100.0 * (1.0 - s(t))  # the way left to the stop: one movement
    two = np.where(t < 0.5, 100.0 - 50.0 * s(t / 0.5), 50.0 - 50.0 * s((t - 0.5) / 0.5))  # two, a stop between
    assert _after_hesitation(t, one, one, 100.0, 1000.0, 0.5) == 0
    i = _after_hesitation(t, two, two, 100.0, 1000.0, 0.5)
    assert abs(t[i] - 0.5) <= 0.03
    assert _after_hesitation(t, two, two, 100.0, 3000.0, 0.5) == 0  # (the second movement under 2 % of the size)
    # a short first move out of the stop (the second in arrival order): 30 px of the 100, its peak 0.43 of the
    # whole movement's, is a movement of its own; 15 px (0.18 of the peak) is a slow start, not a hesitation
    for short, found in ((30.0, True), (15.0, False)):
        way = np.where(t < 0.5, 100.0 - (100.0 - short) * s(t / 0.5), short - short * s((t - 0.5) / 0.5))
        i = _after_hesitation(t, way, way, 100.0, 1000.0, 0.5)
        assert (abs(t[i] - 0.5) <= 0.03) if found else i == 0, (short, i)


@pytest.mark.parametrize("name,seed,key,limit", [("mid-hold", 18, 2, 0.75), ("two-keys.json", 12, 1, 0.75),
                                                 ("pendulum-decay", 9, 12, 0.75), ("turn-corner", 14, 4, 0.75)])
def test_a_hesitation_on_the_way_into_a_stop_leaves_the_arrival_to_the_last_move(name, seed, key, limit):
    # sloppy: the hand hesitates (its speed under 0.3 of the way's peak) on its way into a hold or the end and then
    # moves on into it; one minimum-jerk fit over both moves put the stop 0.09-0.11 s off (was: +2.60, +2.16,
    # +2.13, -2.39 frames)
    fs = next(s for s in all_scenes() if s.name == name)
    err, case = _errors(fs, "sloppy", seed)
    assert case.take.key_kind[key] in ("arrive", "end") and case.take.hesitations.shape[0] >= 1
    assert abs(err[key]) <= limit, err[key]


def test_after_hesitation_on_the_way_in_asks_a_deeper_dip():
    from retime.stops import _after_hesitation

    t = np.linspace(0.0, 1.0, 401)
    s = lambda x: 10 * x ** 3 - 15 * x ** 4 + 6 * x ** 5  # noqa: E731
    # two moves whose speed between them falls to 0.4 of their peaks (the second begins before the first ends)
    way = 100.0 - 50.0 * s(np.clip(t / 0.575, 0, 1)) - 50.0 * s(np.clip((t - 0.425) / 0.575, 0, 1))
    v = -np.gradient(way, t)
    m = (t > 0.3) & (t < 0.7)
    assert 0.3 < v[m].min() / v.max() < 0.5
    assert abs(t[_after_hesitation(t, way, way, 100.0, 1000.0, 0.5)] - 0.5) <= 0.03
    assert _after_hesitation(t, way, way, 100.0, 1000.0, 0.3) == 0


@pytest.mark.parametrize("preset, limit", [("careful", 0.5), ("sloppy", 1.5), ("mouse", 1.0)])
def test_a_final_hold_the_take_ends_soon_after_is_reached_when_the_pen_stops(preset, limit):
    # seed 8 of the head's ease into its final hold: the take ends 69 ms after the pen comes to rest, and the
    # last key before the hold is 1.2 % of the size away (too near for the movement's fit); a rest of 0.12 s is
    # not there, so the arrival fell back on the dwell radius, 92 ms before the pen stopped (was: -2.21 careful,
    # -2.27 sloppy, -2.10 mouse)
    fs = next(s for s in _scenes("hold") if s.name == "head-fcurves-final-hold")
    err, case = _errors(fs, preset, seed=8)
    assert case.take.key_kind[38] == "arrive"
    assert case.take.t[-1] - case.take.t[0] - case.truth[38] < 0.1  # (the short rest this is about)
    assert abs(err[38]) <= limit, err[36:]


@pytest.mark.parametrize("name,limit", [("letter-brace", 1.5), ("two-keys.json", 1.0)])
def test_an_end_the_hand_overshot_and_settled_back_to_is_read_at_the_rest(name, limit):
    # seed 9, sloppy: the hand runs on past the end (7 px, more than four shakes) and settles back within four
    # shakes of it; every window of the movement's fit failed its run-past check, the rest was too near the end
    # to count as beside it, and the end went to where the pen first crossed the end's line, still moving
    # (was: -3.01 and -2.76 frames)
    fs = next(s for s in all_scenes() if s.name == name)
    err, _ = _errors(fs, "sloppy", 9)
    assert abs(err[-1]) <= limit, err[-1]


def test_a_real_mouse_stepping_onto_the_end_is_not_an_overshoot():
    # real Omniglot strokes whose last report is a whole step onto the end after a pause a pixel before it: the
    # pause is within four shakes of the end, but the mouse never got further from the end once it reached it, so
    # it is no hand settling back from an overshoot; the end stays at the last report (a first version of the
    # overshoot rule put these 0.5-2.1 frames early)
    from benchmarks.real_strokes import all_strokes

    names = {"Latin/character24/0706_12.txt#0", "Sanskrit/character09/0859_03.txt#3",
             "Sanskrit/character35/0885_03.txt#0"}
    strokes = [s for s in all_strokes(("omniglot-mouse",)) if s.name in names]
    assert len(strokes) == 3
    for s in strokes:
        err, _ = _real(s)
        assert abs(err[-1]) <= 0.25, (s.name, err[-1])


# A mouse resting in a turn: its top shows no noise, so the still samples are those that agree exactly.
# bounce.gltf, seeds 6 and 14: the mouse rests 0.16 s in the bounce's lowest row and flickers a pixel sideways
# and back meanwhile, which moves the depth into the turn by 0.03 px; only the part before the flicker was read
# as still, at its middle (was: -1.11 frames; the first key of every seed 12, 14, 17, 18 was -0.9 or so).
# turn-bezier-flat, seeds 3 and 17: the turn runs oblique to the pixels' rows, so a step sideways moves the depth
# by 0.17 px, more than the noiseless take's level (0.11 px): only the samples of the highest value, a short part
# of the rest, were still (was: -1.02 and -1.15 frames, -0.9 to -1.4 on nine of 20 seeds); with the device's
# step the rest is the samples within a step of the top, sideways steps merged
@pytest.mark.parametrize("name, key, seeds, limit", [("bounce.gltf", 1, (6, 14), 0.35),
                                                     ("turn-bezier-flat", 4, (3, 17), 0.4)])
def test_a_mouse_resting_in_a_turn_turns_at_the_middle_of_its_rest(name, key, seeds, limit):
    fs = next(s for s in all_scenes() if s.name == name)
    for seed in seeds:
        err, case = _errors(fs, "mouse", seed)
        assert case.take.key_kind[key] == "turn"
        assert abs(err[key]) <= limit, (seed, err[key])


def test_still_tolerance_reaches_down_through_a_devices_sideways_steps_only():
    from retime.follow import still_tolerance

    # a mouse's top: 10 samples at 0.344, 7 at 0.316 (a pixel sideways), 5 at -0.655 (a row up): the still
    # samples reach down to 0.316, not to the next row
    top = np.array([0.344] * 10 + [0.316] * 7 + [-0.655] * 5)
    assert still_tolerance(top, 1e-6, 0.165) == pytest.approx(0.028 + 1e-6, abs=1e-12)
    # a smooth, noiseless top (every sample its own value): the noise level only
    smooth = -np.linspace(-1.0, 1.0, 41) ** 2
    assert still_tolerance(smooth, 1e-6, 0.165) == 1e-6
    from retime.jit import numba_available

    if numba_available():
        from retime.still_kernels import still_tolerance as kernel

        for t in (top, smooth, np.array([0.344] * 4 + [0.2] * 4)):
            assert kernel(t, 1e-6, 0.165) == still_tolerance(t, 1e-6, 0.165)


def test_after_hesitation_finds_a_hesitation_whose_far_move_is_the_slower():
    from retime.stops import _after_hesitation

    t = np.linspace(0.0, 1.0, 401)
    s = lambda x: 10 * x ** 3 - 15 * x ** 4 + 6 * x ** 5  # noqa: E731  (a minimum-jerk movement, 0 -> 1)
    # two moves, a stop between (in arrival order: the far one first); 40 px then 60 px in the same time, so the
    # far move's peak is 2/3 of the near one's: still a move of its own (was: none found, the far move under 0.9
    # of the way's peak)
    way = np.where(t < 0.5, 100.0 - 40.0 * s(t / 0.5), 60.0 - 60.0 * s((t - 0.5) / 0.5))
    assert abs(t[_after_hesitation(t, way, way, 100.0, 1000.0, 0.5)] - 0.5) <= 0.03
    # a far "move" of 5 px of the 100 (its peak under a tenth of the near move's) is a slow start, no hesitation
    way = np.where(t < 0.5, 100.0 - 5.0 * s(t / 0.5), 95.0 - 95.0 * s((t - 0.5) / 0.5))
    assert _after_hesitation(t, way, way, 100.0, 1000.0, 0.5) == 0


@pytest.mark.parametrize("name,seed,key,limit", [("two-keys.json", 15, 0, 1.0), ("pendulum-decay", 10, 0, 0.5),
                                                 ("turn-bezier-flat", 11, -1, 0.5), ("mid-hold", 16, 3, 0.5)])
def test_a_hesitation_after_the_fastest_part_of_the_way_splits_the_movement(name, seed, key, limit):
    # sloppy: the hand hesitates on its way between a stop (the start, a hold it leaves, the end) and the next key,
    # but its move on the far side of the hesitation is slower than the one next to the stop (two-keys seed 15:
    # 0.83 of it), so the rule that the far side reach 0.9 of the way's peak found no hesitation and the fit over
    # both moves left the stop 0.05-0.11 s off (was: +2.69, +1.25, -1.23, +1.17 frames)
    fs = next(s for s in all_scenes() if s.name == name)
    err, case = _errors(fs, "sloppy", seed)
    assert case.take.key_kind[key] in ("start", "leave", "end") and case.take.hesitations.shape[0] >= 1
    assert abs(err[key]) <= limit, err[key]


@pytest.mark.parametrize("preset,seed,limit", [("sloppy", 15, 1.0), ("sloppy", 3, 0.5), ("careful", 17, 0.2)])
def test_an_end_just_past_the_last_key_is_timed_at_the_rate_the_pen_passed_the_keys(preset, seed, limit):
    # baked-1000keys: the last key is 6.6 px (0.1 % of the path) before the end, no movement to fit; the end was
    # read on the pen's rest after it ran 3 px past the end and settled back (sloppy seed 15: 0.22 s late), or on
    # the last fraction of a pixel of a careful hand's creep (early); the pen passes the keys before it at the
    # rate of the intended timing, and the end's old time after the last key takes that rate (was: +5.39, +2.19,
    # -0.50 frames)
    fs = next(s for s in all_scenes() if s.name == "baked-1000keys")
    err, case = _errors(fs, preset, seed)
    assert case.take.key_kind[-1] == "end"
    assert abs(err[-1]) <= limit, err[-1]


def test_a_mouse_that_stands_short_of_the_end_and_jumps_onto_it_is_not_timed_at_the_keys_rate():
    # Omniglot Latin/character18/0700_02 stroke 0: the mouse stands 16 px short of the end for 0.12 s after the last
    # key and its last report jumps onto it; the end is that report (at the keys' rate it came 1.9 frames early)
    from benchmarks import real_strokes as rs

    stroke = next(s for s in rs.all_strokes() if s.name == "Latin/character18/0700_02.txt#0")
    case = rs.make_case(stroke)
    err = (case.retimed("auto") - case.truth) * FPS
    assert abs(err[-1]) <= 0.5, err[-1]


@pytest.mark.parametrize("preset,seed,limit", [("sloppy", 9, 0.5), ("sloppy", 7, 0.6), ("careful", 19, 0.3),
                                               ("mouse", 19, 0.4)])
def test_a_final_hold_just_past_the_last_key_is_reached_as_the_keys_timing_runs_on(preset, seed, limit):
    # head-fcurves-final-hold: the last key is 12.9 px (1 % of the path) before the final hold, too near for the
    # movement's fit; the arrival was read on the pen's rest, late on every seed (careful +0.08..+0.67, sloppy up to
    # +1.77); the keys' performance times over the last 0.5 s of old time, fitted by a quadratic, run on to the
    # hold's old time (was: +1.77, +1.20, +0.67, -0.87 frames)
    fs = next(s for s in all_scenes() if s.name == "head-fcurves-final-hold")
    err, case = _errors(fs, preset, seed)
    assert case.take.key_kind[38] == "arrive"
    assert abs(err[38]) <= limit, err[38]


def test_a_take_resting_on_both_ends_of_the_path_is_kept_where_it_was_drawn():
    # two-keys sloppy seed 19: the take starts and ends on the path's ends (3 and 0.7 px off, of a 1066 px path) and
    # wobbles 3 px sideways between them; the refit normalisation (scale 1.025, rotation -0.63 deg, a 16 px shift)
    # fitted that wobble better and moved the take's rest at the end 20 px (1.8 % of the size) past the path's end,
    # along a nearly straight path, so the end came 3.12 frames late; a similarity is fixed by two points, and the
    # only one that leaves both of the pen's rests where they were is the take as drawn (the end: +1.17 frames, the
    # start -0.64, was +0.03)
    fs = next(s for s in all_scenes() if s.name == "two-keys.json")
    err, case = _errors(fs, "sloppy", 19)
    assert case.take.key_kind[-1] == "end"
    assert abs(err[-1]) <= 1.5, err[-1]
    assert abs(err[0]) <= 1.0, err[0]
    from retime.robust import ends_as_drawn

    M = case.motion.screen
    assert ends_as_drawn(case.take.xy[:, :2], M, float(np.linalg.norm(np.ptp(M, axis=0))))


def test_ends_as_drawn_needs_both_ends_on_the_path_and_the_ends_apart():
    from retime.robust import ends_as_drawn

    s = np.linspace(0.0, 1.0, 200)
    path = np.column_stack([1000.0 * s, 100.0 * np.sin(np.pi * s)])
    size = float(np.linalg.norm(np.ptp(path, axis=0)))
    wobble = path + np.column_stack([np.zeros_like(s), 4.0 * np.sin(3 * np.pi * s)])
    assert ends_as_drawn(wobble, path, size)
    shifted = wobble + np.array([0.0, 0.02 * size])  # drawn beside the path: its ends off both of the path's
    assert not ends_as_drawn(shifted, path, size)
    lead_in = np.vstack([path[:1] - np.array([[30.0, 0.0]]), wobble])  # a lead-in before the start
    assert not ends_as_drawn(lead_in, path, size)
    a = np.linspace(0.0, 2.0 * np.pi, 200)
    loop = np.column_stack([300.0 * np.cos(a), 300.0 * np.sin(a)])  # a closed path: its ends fix no rotation
    assert not ends_as_drawn(loop, loop, float(np.linalg.norm(np.ptp(loop, axis=0))))


@pytest.mark.parametrize("name, seed", [("two-keys.json", 0), ("two-keys.json", 3), ("two-keys.json", 5),
                                        ("pendulum.gltf", 0), ("turn-cubicspline", 1), ("mid-hold", 3)])
def test_a_hand_without_tremor_that_overshoots_the_end_and_settles_back_is_timed_by_its_movement(name, seed,
                                                                                                 monkeypatch):
    # the sloppy hand with its tremor off (a tablet driver's smoothing takes it out) still overshoots the end by
    # ~3 px and settles back on it: its shake reads 0.1 px, so the rest radius is 1.5 px, under the overshoot, and
    # every window of the end's fit was taken for a take drawn on past the end; the end was read where the pen
    # came to rest after settling, 5.8 frames late (two-keys, now -0.65, +0.76, -1.68: stops.settles_back); on the
    # other three the normalisation also left the rest 1.5-3 px beside the path's end, short of it, where the
    # still pen was read directly (now +0.02, +0.03, +0.14: the rest's offset taken off, pen_rest.stop_at_rest)
    from dataclasses import replace

    import benchmarks.fidelity_scenes as fsm

    orig = fsm.performer_params
    monkeypatch.setattr(fsm, "performer_params", lambda name: replace(orig(name), tremor=0.0))
    fs = next(s for s in all_scenes() if s.name == name)
    err, case = _errors(fs, "sloppy", seed)
    assert case.take.key_kind[-1] == "end"
    assert abs(err[-1]) <= 2.0, err[-1]


def test_a_start_is_read_on_the_first_movement_not_on_the_fastest_one(monkeypatch):
    # 400-key bounce, sloppy without tremor, seed 3: the pen lands, glides 3 px onto the start, rests 0.27 s and
    # sets off on a first bounce that peaks at 1150 px/s and slows into its key, before a later one at 2700 px/s;
    # the onset's rise (5 to 40 % of the peak above the rest) was taken of the fastest, and spanned the first
    # bounce and its slowing, the fit extrapolated to before the take, and the start fell back to the take's
    # first sample, 12.4 frames early (now +0.23: onsets.first_peak)
    from dataclasses import replace

    import benchmarks.fidelity_scenes as fsm

    orig = fsm.performer_params
    monkeypatch.setattr(fsm, "performer_params", lambda name: replace(orig(name), tremor=0.0))
    err, case = _errors(_by_name("bounce-400keys"), "sloppy", 3)
    assert case.take.key_kind[0] == "start"
    assert abs(err[0]) <= 1.0, err[0]


def test_first_peak_is_the_first_movements():
    from retime.onsets import first_peak

    t = np.linspace(0.0, 1.0, 201)
    one = np.exp(-(((t - 0.2) / 0.05) ** 2))  # a movement peaking at 0.2 s
    two = one + 2.5 * np.exp(-(((t - 0.7) / 0.05) ** 2))  # and a faster one after it
    assert t[first_peak(one)] == pytest.approx(0.2)
    assert t[first_peak(two)] == pytest.approx(0.2)
    # a speed that keeps rising, or one that only eases a little before rising on, has its overall peak
    assert first_peak(t) == 200
    ramp = t + 0.1 * np.sin(20 * t)
    assert first_peak(ramp) == int(np.argmax(ramp))
    # a first bump under a quarter of the peak is no movement of its own
    small = 0.2 * one + 2.5 * np.exp(-(((t - 0.7) / 0.05) ** 2))
    assert t[first_peak(small)] == pytest.approx(0.7)


def test_a_careful_hand_without_tremor_reads_baked_corners_at_their_keys(monkeypatch):
    # the bend correction of jitter_level without its mean-square gate took the shake of a careful hand without
    # tremor for a bend, and its level fell to where the dense corners of baked keys read 1.1-1.7 frames early
    # (seeds 0-2; 0.12 at most with the gate)
    from dataclasses import replace

    import benchmarks.fidelity_scenes as fsm

    orig = fsm.performer_params
    monkeypatch.setattr(fsm, "performer_params", lambda name: replace(orig(name), tremor=0.0))
    err, case = _errors(_by_name("baked-1000keys"), "careful", 0)
    turns = np.array([k == "turn" for k in case.take.key_kind])
    assert turns.any() and np.max(np.abs(err[turns])) <= 0.5, np.max(np.abs(err[turns]))


def test_a_key_beside_the_paths_tip_that_the_pen_runs_through_is_timed_where_it_passed():
    # test_retime_properties' performed timing, seed 1815 (auto tangents, a hierarchy, shared key times): the
    # path turns 151 degrees 2.2 px of arc before its middle key, slowly, and the take traces it exactly at 1 kHz.
    # The turn was read at the pen's tip and moved on to the key by the coarse map's rate there, 0.03 where the
    # dense match jumps the corner: the key came 59 ms early.  The pen runs through the key's point on the way
    # out of its turn only, sampled finely about it: its closest approach times the key.
    from tests.scenes import traced_exactly

    scene, anim, target, T, xy, view, true = traced_exactly(1815, "auto", hierarchy=True, shared_times=True)
    res = retime_animation(scene, anim, target, Performance(T, xy), RetimeOptions(samples=4000, smoothing=0),
                           view_factory=lambda w: view)
    followed = [a for a in res.anchors if a.kind == "key"]
    assert len(followed) == 1
    a = followed[0]
    assert abs(a.T0 - float(true(np.array([a.t0]))[0])) <= 0.002, (a, float(true(np.array([a.t0]))[0]))


def test_a_mouse_whose_last_pixel_before_a_hold_is_one_report_arrives_where_its_reports_slow_to_a_stop():
    # ease-final-hold, mouse, seed 18: the mouse reports its last pixel 130 ms before the pen stops (the last
    # fraction of a pixel creeps unseen) and nothing more until the take ends 0.95 s later.  The movement's fit
    # on the held reports found no rest beyond its stop, and the arrival fell to the distance from the rest,
    # whose power fit ran over the one report between the shake and the reach: 7.9 frames late, in the silent
    # gap (rest_edge now reads one or two steps where the pen crossed the shake: 3.2 frames early).  Fitted
    # on the moments the reports changed, the pen half way between two pixels then (pen_rest.reports), the
    # movement shows its stop: within half a frame.
    err, case = _errors(_by_name("ease-final-hold"), "mouse", 18)
    k = list(case.take.key_kind).index("arrive")
    assert abs(err[k]) <= 1.0, err[k]


@pytest.mark.parametrize("name,seed", [("bounce.gltf", 6), ("letter-m", 16), ("mid-hold", 25)])
def test_a_steady_hand_that_runs_3_px_past_the_end_and_settles_back_arrived_where_it_crossed(name, seed):
    # a hand without tremor (sloppy-steady) overshoots the path's end by 2.9-3 px and settles back onto it 0.25 s
    # later: under 0.3 % of the path's size past it, so not read as a run past, and the distance reading timed the
    # arrival where the pen came to rest after settling back (was: +5.87, +5.82 and +5.88 frames); a pen that comes
    # back from beyond where it rests by more than a rest radius ran past it, and reached its rest where it first
    # crossed the rest's line (mid-hold seed 25: the take's normalisation onto the path puts that rest 6.3 px short
    # of the path's end, so the pen never crosses the end's own line)
    err, case = _errors(_by_name(name), "sloppy-steady", seed)
    assert case.take.key_kind[-1] == "end"
    assert abs(err[-1]) <= 1.25, err[-1]


def test_a_steady_hand_resting_beside_a_hold_beyond_its_point_has_not_run_past_it():
    # mid-hold seed 16 (sloppy-steady): the hand's wobble holds it at rest 1.5-2 px beyond the hold's point along the
    # path; it came straight in and never came back, so the arrival is not the crossing of the point's line (a first
    # version of the rule above, on how far beyond the point the pen got alone, read it there: -1.96 frames)
    err, case = _errors(_by_name("mid-hold"), "sloppy-steady", 16)
    assert case.take.key_kind[2] == "arrive"
    assert abs(err[2]) <= 0.25, err[2]


@pytest.mark.parametrize("preset,limit", [("careful-steady", 1.0), ("mouse", 1.5)])
def test_a_pen_seen_still_only_after_settling_back_from_its_overshoot_arrived_before(preset, limit):
    # bounce-400keys seed 20: the hand runs 0.5 px past the path's end (well inside a rest radius) and settles
    # back over 0.18 s; seen without noise (a hand without tremor; a mouse's silence), the distance reading timed
    # the arrival where the pen stood still, after the settling (was: +3.66 and +3.45 frames); it came from beyond
    # the point there, so it arrived where it first crossed the rest's line on the way in
    err, case = _errors(_by_name("bounce-400keys"), preset, 20)
    assert case.take.key_kind[-1] == "end"
    assert abs(err[-1]) <= limit, err[-1]


@pytest.mark.parametrize("preset,seed", [("careful-steady", 25), ("sloppy-steady", 24)])
def test_a_pen_still_for_a_short_reaction_lag_leaves_where_it_first_moves(preset, seed):
    # baked-1000keys: the hand lands beside the start, glides onto it and stands still for 50 ms (a reaction lag of
    # 0.10 s; 0.3 s after a 3 px glide, sloppy-steady), then sets off at the baked curve's full speed: a rest too
    # short for the 0.12 s of the distance reading, whose onset the speed's smoothing smears into it, and the start
    # stayed at the take's first sample (was: -2.48 and -7.30 frames); a pen that stands exactly still there is
    # read where it first moves
    err, case = _errors(_by_name("baked-1000keys"), preset, seed)
    assert case.take.key_kind[0] == "start"
    assert abs(err[0]) <= 0.25, err[0]


def test_real_mouse_strokes_held_still_briefly_after_the_press_start_when_the_mouse_moves():
    # real Omniglot strokes whose first move comes 0.03-0.12 s after the press (88 of them): the mouse's repeated
    # position is a rest too short for the distance reading, and the start stayed at the first sample (median
    # 0.95 frame early); read where the still mouse first moves: median 0.43 (a mouse that jumps off in a report or
    # two and then stands still has left: those are not read so)
    from benchmarks.real_strokes import all_strokes

    strokes = []
    for s in all_strokes(("omniglot-mouse",)):
        moved = np.nonzero(np.any(s.xy != s.xy[0], axis=1))[0]
        if moved.size and 0.03 <= s.t[moved[0]] - s.t[0] < 0.12:
            strokes.append(s)
    assert len(strokes) >= 50
    err = np.array([_real(s)[0][0] for s in strokes])
    assert np.median(np.abs(err)) <= 0.6, np.median(np.abs(err))


def test_a_pen_still_after_gliding_onto_the_start_leaves_where_it_first_moves_from_there():
    # letter-ell seed 28 (sloppy-steady): the hand lands 3 px beside the start, glides onto it in 0.24 s, stands still
    # for 0.24 s and makes a short move into a hesitation; the slide's reading on the speed fitted the short move's
    # rise back into the still stretch (was: -3.10 frames); a pen seen still after a glide is read where it first
    # moves from its still stretch
    err, case = _errors(_by_name("letter-ell"), "sloppy-steady", 28)
    assert case.take.key_kind[0] == "start"
    assert abs(err[0]) <= 0.25, err[0]


@pytest.mark.parametrize("name,preset,seed", [("turn-cubicspline", "careful", 52), ("turn-cubicspline", "careful-steady", 52),
                                              ("turn-corner", "careful", 44), ("turn-corner", "sloppy-steady", 44),
                                              ("bounce.gltf", "careful-steady", 21)])
def test_a_start_that_hesitates_on_its_way_out_is_not_fitted_back_into_the_rest(name, preset, seed):
    # the pen leaves the start and hesitates a quarter of the way to the first key, too shallow a dip for the
    # movement's fit to cut there; one quintic over the whole way bent to it by starting 0.09-0.12 s early, while
    # the pen still rested (was: -2.86, -2.78, -2.28, -2.97, -2.16 frames); the pen's way from four rest radii to
    # one allows no start so early, and the speed's reading times it
    err, case = _errors(_by_name(name), preset, seed)
    assert case.take.key_kind[0] == "start"
    assert case.take.hesitations.shape[0] >= 1
    assert abs(err[0]) <= 0.5, err[0]


def test_onset_by_speed_fits_the_rise_up_to_a_hesitation_not_through_it():
    # a rest with tremor, then a minimum-jerk rise to 500 px/s that hesitates (its speed falls to 200) before the
    # stroke's movement at 1,500: the rise from 5 % to 40 % of that later peak ran through the dip, and the power
    # fit over it put the onset 0.22 s early, in the rest (bounce-400keys careful seed 41: -1.86 frames); one
    # movement's rise ends where its speed first falls back by a quarter, and is read to 40 % of its own top
    from retime.onsets import onset_by_speed

    rng = np.random.default_rng(5)
    t = np.arange(0.0, 1.2, 0.005)
    t0 = 0.3
    v = np.where(t < t0, 0.0, 500.0 * np.clip((t - t0) / 0.1, 0, 1) ** 2)
    v = np.where(t > t0 + 0.1, 500.0 - 300.0 * np.sin(np.pi * np.clip((t - t0 - 0.1) / 0.1, 0, 1)), v)
    v = np.where(t > t0 + 0.2, 500.0 + 1000.0 * np.sin(0.5 * np.pi * np.clip((t - t0 - 0.2) / 0.15, 0, 1)), v)
    g = np.concatenate([[0.0], np.cumsum(0.5 * (v[1:] + v[:-1]) * np.diff(t))])
    X = np.column_stack([g, 0 * g]) + rng.normal(0, 0.15, (t.size, 2))
    got = onset_by_speed(t, X, np.array([1.0, 0.0]), 0, t.size - 1, 400.0, 0.15)
    assert got is not None and abs(got - t0) <= 0.015, got
    err, case = _errors(_by_name("bounce-400keys"), "careful", 41)
    assert case.take.key_kind[0] == "start"
    assert abs(err[0]) <= 0.5, err[0]


@pytest.mark.parametrize("seed,key", [(47, 752), (39, 661), (35, 752)])
def test_a_steady_hands_hook_beside_a_baked_corner_is_its_turn(seed, key):
    # baked-1000keys without tremor: the hand dwells at the corner and hooks 0.8 px further into it, coming no
    # nearer the key's point than 0.3 px, over twice its three shakes; the dwell's reading needed the pen within
    # those, so the turn was read in a window half way to keys 0.6 px away, which cut the hook, at the pen's closest
    # approach (was: -1.10, -1.04, +1.11 frames); a pen whose closest sample is no nearer the corner's inside than
    # the point has reached it
    err, case = _errors(_by_name("baked-1000keys"), "careful-steady", seed)
    assert case.take.key_kind[key] == "turn"
    assert abs(err[key]) <= 0.3, err[key]


@pytest.mark.parametrize("name,preset,seed,limit", [("two-keys.json", "careful", 42, 1.0),
                                                    ("two-keys.json", "careful-steady", 42, 1.0),
                                                    ("two-keys.json", "mouse", 42, 2.0),
                                                    ("turn-bezier-flat", "careful-steady", 30, 1.0)])
def test_an_end_fitted_after_the_pen_came_to_rest_is_no_movement_of_the_pens(name, preset, seed, limit):
    # two-keys seed 42: a hesitation 0.4 s before the end, then a slow 70 px/s stretch into it; one quintic over the
    # way in bent to that by stopping 0.12-0.16 s after the pen did (was: +2.81, +2.83, +3.86 frames; turn-bezier-flat
    # +1.72); the pen's way from four rest radii to one allows no stop so late, and the other readings time it
    err, case = _errors(_by_name(name), preset, seed)
    assert case.take.key_kind[-1] == "end"
    assert abs(err[-1]) <= limit, err[-1]


@pytest.mark.parametrize("name,preset,seed,limit", [("ease-final-hold", "sloppy", 28, 3.0),
                                                    ("two-keys.json", "sloppy-steady", 10, 1.0)])
def test_a_shaking_or_overshooting_hand_keeps_its_fitted_arrival(name, preset, seed, limit):
    # the bound on a late arrival holds only for a pen whose shake does not set its rest radius (a shake of its own
    # crosses the radius early: ease-final-hold sloppy seed 28 went +2.22 -> +6.92 frames) and that does not run past
    # the point by half the radius (an overshoot speeds the way in: two-keys sloppy-steady seed 10, -0.41 -> -2.50)
    err, case = _errors(_by_name(name), preset, seed)
    k = list(case.take.key_kind).index("arrive") if "arrive" in list(case.take.key_kind) else len(err) - 1
    assert abs(err[k]) <= limit, err[k]
