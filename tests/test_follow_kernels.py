"""The compiled reading of :func:`retime.follow.follow_keys` against its numpy fallback.

The kernels (:mod:`retime.follow_kernels`) reproduce numpy's arithmetic
(its interpolation, pairwise sums, median, and the order of OpenBLAS's
products), so on the machine they were checked against the two paths agree
bit for bit; the tests ask for 1e-9 s (1e-9 px), which any BLAS meets.  The
takes are the performer model's (:mod:`capture.performer`, through the
fidelity benchmark's scenes): careful, sloppy and noiseless hands, turns,
holds, dwells and a bounce.
"""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("numba")

import retime.follow as F  # noqa: E402
import retime.follow_kernels as K  # noqa: E402
import retime.still_kernels as SK  # noqa: E402
from benchmarks.fidelity_scenes import all_scenes, make_take  # noqa: E402
from retime.jit import without_numba  # noqa: E402
from retime.performance import Performance  # noqa: E402
from retime.retime import RetimeOptions, retime_animation  # noqa: E402


def _recorded(cases) -> list[tuple[tuple, dict]]:
    """follow_keys' arguments in the retiming of each ``(scene, animation, target, take, view_factory)``."""
    calls: list[tuple[tuple, dict]] = []
    orig = F.follow_keys

    def spy(*a, **k):
        calls.append((a, k))
        return orig(*a, **k)

    F.follow_keys = spy
    try:
        for scene, animation, target, take, view_factory in cases:
            retime_animation(scene, animation, target, take, RetimeOptions(method="auto"), view_factory=view_factory,
                             measure=False)
    finally:
        F.follow_keys = orig
    return calls


def _calls(scene_class: str, preset: str, seed: int, limit: int = 2) -> list[tuple[tuple, dict]]:
    """follow_keys' arguments in the retiming of the first ``limit`` scenes of a class by a performer."""
    def cases():
        for fs in all_scenes((scene_class,))[:limit]:
            take = make_take(fs, preset, seed).take
            yield fs.scene, fs.animation, fs.target, Performance(take.t, take.xy[:, :2]), fs.view_factory()

    return _recorded(cases())


def _both(a: tuple, k: dict) -> tuple[F.KeyTimes, F.KeyTimes]:
    fast = F.follow_keys(*a, **k)
    with without_numba():
        slow = F.follow_keys(*a, **k)
    return fast, slow


def _dense_corners_of(a: tuple, k: dict) -> tuple[np.ndarray, np.ndarray]:
    """follow_keys' dense corners for its arguments ``a`` (default reach and angles)."""
    motion, key_idx = a[0], np.asarray(a[3])
    s_key = motion.arc[key_idx]
    _, reach = F._key_reach(motion, s_key, 0.01)
    return F._dense_corners(motion, key_idx, s_key, reach, 0.01 * motion.size, 0.0)


CASES = [
    ("turnaround", "careful", 0),
    ("turnaround", "sloppy", 1),
    ("turnaround", "careful-jitterfree", 0),
    ("hold", "sloppy", 0),
    ("hold", "careful-jitterfree", 2),
    ("pendulum", "careful", 0),
    ("letters", "sloppy", 0),
    ("loops", "careful-jitterfree", 1),
    ("baked1000", "careful", 0),  # corners over dense keys (follow._dense_corners): a turn read over its dwell
    ("baked1000", "sloppy", 5),  # a pass beside such a corner crossed again on the way out (read on its side)
    ("baked1000", "sloppy-steady", 0),  # such a corner's overshoot beyond three shakes, in its dwell
]


@pytest.mark.parametrize("scene_class,preset,seed", CASES)
def test_the_kernel_reads_every_key_as_the_numpy_path(scene_class, preset, seed):
    calls = _calls(scene_class, preset, seed)
    assert calls, "the retiming never followed its keys"
    keys = dense_turns = 0
    for a, k in calls:
        fast, slow = _both(a, k)
        assert fast.kind == slow.kind
        dense_turns += int(np.sum(_dense_corners_of(a, k)[0]))
        np.testing.assert_allclose(fast.T, slow.T, rtol=0, atol=1e-9)
        np.testing.assert_allclose(fast.distance, slow.distance, rtol=0, atol=1e-9)
        np.testing.assert_allclose(fast.confidence, slow.confidence, rtol=0, atol=1e-9)
        keys += len(slow.T)
    assert keys > 0
    if scene_class == "baked1000":
        assert dense_turns >= 5  # (the case tests the dense corners' window in both paths)


def test_the_kernel_reads_the_real_pen_strokes_as_the_numpy_path():
    # the PenPartner hover strokes: turns read at the pen's closest approach because their furthest reach into the
    # corner is the edge of their window, where the pen reaches as far just outside (stroke 0 key 9, stroke 1 key 37)
    from benchmarks.real_strokes import all_strokes, make_case

    cases = (make_case(stroke) for stroke in all_strokes(("penpartner-pen",)))
    calls = _recorded((c.scene, c.animation, c.target, Performance(c.take.t, c.take.xy), c.view_factory())
                      for c in cases)
    assert len(calls) == 2
    _assert_same(calls)


def _assert_same(calls: list[tuple[tuple, dict]]) -> None:
    """Both paths read every recorded call's keys alike (kinds, times, distances)."""
    for a, k in calls:
        fast, slow = _both(a, k)
        assert fast.kind == slow.kind
        np.testing.assert_allclose(fast.T, slow.T, rtol=0, atol=1e-9)
        np.testing.assert_allclose(fast.distance, slow.distance, rtol=0, atol=1e-9)


def test_the_kernel_reads_a_pass_through_beside_a_tip_as_the_numpy_path():
    # a path traced exactly whose middle key lies 2.2 px of arc past its tip, on the pen's way out (tests/
    # test_fidelity_regressions.py), and the real mouse strokes whose corner keys the pen runs through so
    # (Omniglot Greek 0414_12 stroke 0 key 7, Sanskrit 0890_19 stroke 2 key 3): closest approach, both paths
    from benchmarks.real_strokes import all_strokes, make_case
    from tests.scenes import traced_exactly

    scene, anim, target, T, xy, view, _ = traced_exactly(1815, "auto", hierarchy=True, shared_times=True)
    names = {"Greek/character21/0414_12.txt#0", "Sanskrit/character40/0890_19.txt#2"}
    strokes = [make_case(s) for s in all_strokes(("omniglot-mouse",)) if s.name in names]
    assert len(strokes) == 2
    calls = _recorded([(scene, anim, target, Performance(T, xy), lambda w: view)]
                      + [(c.scene, c.animation, c.target, Performance(c.take.t, c.take.xy), c.view_factory())
                         for c in strokes])
    assert len(calls) == 3
    _assert_same(calls)


def _signals(rng: np.random.Generator):
    """Tops of turns as _peak_time sees them: sharp, smooth, lopsided, shaky, still dwells, noiseless."""
    for n in (5, 9, 14, 23, 40, 77, 150, 260):
        t = np.sort(rng.uniform(0.0, 1.0, n)) if n < 20 else np.arange(n) / 200.0
        t = t - t[n // 2]
        for shape in ("corner", "parabola", "lopsided", "dwell"):
            if shape == "corner":
                g = -np.abs(t) * 300.0
            elif shape == "parabola":
                g = -(t ** 2) * 4000.0
            elif shape == "lopsided":
                g = np.where(t < 0, 900.0 * t, -150.0 * t)
            else:
                g = -np.maximum(np.abs(t) - 0.05, 0.0) * 200.0
            for noise in (0.0, 1e-9, 0.05, 0.6):
                yield t, g + noise * rng.normal(size=n)


def test_peak_time_kernel_is_the_numpy_peak_time():
    rng = np.random.default_rng(3)
    for level in (0.02, 0.4, 1.5, 3.0):  # (0.02: a take traced exactly, whose top within it is a few samples)
        for t, g in _signals(rng):
            want = F._peak_time(t, g, level, 500.0)
            got, status = K._peak_time(t, g, level, 500.0, 0.025, 0.0)
            assert status == K.OK
            assert abs(got - want) <= 1e-9, (len(t), level)


def test_peak_time_kernel_is_the_numpy_peak_time_on_whole_steps():
    # a mouse's whole pixels seen along a turn's direction: steps of a pixel, and of a fraction of one where the
    # pen steps sideways (``quantum``: the device's step, with which a still dwell is looked for a step deep)
    rng = np.random.default_rng(8)
    read = 0
    for level in (0.1, 0.4, 1.5):
        for t, g in _signals(rng):
            for q in (0.0, 0.5, 1.0):
                steps = np.round(g) + 0.17 * (rng.uniform(size=g.shape[0]) < 0.3)
                want = F._peak_time(t, steps, level, 500.0, quantum=q)
                got, status = K._peak_time(t, steps, level, 500.0, 0.025, q)
                assert status == K.OK
                assert abs(got - want) <= 1e-9, (len(t), level, q)
                read += int(q > 0 and want != F._peak_time(t, steps, level, 500.0))
    assert read > 0  # (the step changes some readings: the branch is exercised)


def test_no_tip_is_fitted_where_none_could_be_taken(monkeypatch):
    # a tip fit is taken only for a peak passed within ``brief`` or on a quiet take: elsewhere _peak_time reads
    # the same time without fitting one (a spy fit that would always be taken is never asked for there)
    rng = np.random.default_rng(7)
    asked, skipped, fitted = [], 0, 0
    real = F._tip_fit
    monkeypatch.setattr(F, "_tip_fit", lambda x, y, jm: asked.append(1) or real(x, y, jm))
    for level in (0.4, 1.5, 3.0):
        for t, g in _signals(rng):
            jm = int(np.argmax(g))
            t0_, t1_ = F._run_above(g, jm, g[jm] - min(level, 2.0))
            quiet = F._quiet_level(g[t0_ : t1_ + 1], level, 500.0)
            if quiet is None and t1_ - t0_ < 6 and level < 2.0:  # (too few top samples: the eleven highest)
                w0, w1 = F._run_above(g, jm, g[jm] - min(F.top_depth(g, jm, 11), 2.0))
                quiet = F._quiet_level(g[w0 : w1 + 1], level, 500.0)
                t0_, t1_ = (w0, w1) if quiet is not None else (t0_, t1_)
            b0, b1 = max(0, t0_ - 2), min(g.shape[0] - 1, t1_ + 2)
            can_fit = b1 - b0 >= 8 and 0 < jm < g.shape[0] - 1
            takeable = t[t1_] - t[t0_] <= 0.025 or quiet is not None
            asked.clear()
            want = F._peak_time(t, g, level, 500.0)
            assert len(asked) <= int(can_fit and takeable)
            skipped += int(can_fit and not takeable)
            fitted += len(asked)
            got, status = K._peak_time(t, g, level, 500.0, 0.025, 0.0)
            assert status == K.OK and abs(got - want) <= 1e-9
    assert skipped > 0 and fitted > 0


def test_top_depth_kernel_is_the_numpy_top_depth():
    # the depth at which the run about a top first holds so many samples, whichever side falls faster, at
    # either end of the signal and on a signal shorter than the count
    rng = np.random.default_rng(5)
    g = np.array([0.0, 1.0, 3.0, 2.5, 0.5])
    assert F.top_depth(g, 2, 2) == 0.5 and F.top_depth(g, 2, 3) == 2.0 and F.top_depth(g, 2, 4) == 2.5 and F.top_depth(g, 2, 9) == 3.0
    for t, g in _signals(rng):
        for j in (0, int(np.argmax(g)), g.shape[0] - 1):
            for count in (1, 7, 11, 300):
                assert SK.top_depth(g, j, count) == F.top_depth(g, j, count)


def test_tip_fit_kernel_is_the_numpy_tip_fit():
    rng = np.random.default_rng(4)
    for t, g in _signals(rng):
        n = t.shape[0]
        if n < 3:
            continue
        jm = int(np.argmax(g))
        jm = min(max(jm, 1), n - 2)
        x = t - t[jm]
        want = F._tip_fit(x, g, jm)
        got = K._tip_fit(x, g, jm)
        assert abs(got[0] - want[0]) <= 1e-12
        assert got[1] == pytest.approx(want[1], rel=1e-9, abs=1e-12)


def test_interp_is_numpys_on_repeated_and_outlying_samples():
    xp = np.array([0.0, 1.0, 1.0, 1.0, 2.0, 3.0, 3.0, 5.0])
    fp = np.array([0.0, 2.0, 3.0, 4.0, 4.0, 1.0, 7.0, 8.0])
    for x in (-1.0, 0.0, 0.5, 1.0, 1.5, 2.0, 3.0, 4.0, 5.0, 6.0):
        assert K._interp(x, xp, fp) == np.interp(x, xp, fp), x
    rng = np.random.default_rng(5)
    for n in (2, 3, 4, 5, 9, 100):
        xp = np.sort(rng.normal(size=n))
        fp = rng.normal(size=n)
        for x in rng.normal(size=20):
            assert K._interp(x, xp, fp) == np.interp(x, xp, fp)


def test_sums_are_numpys_pairwise_sums():
    rng = np.random.default_rng(6)
    for n in (1, 7, 8, 9, 127, 128, 129, 300, 1000, 4099):
        a = rng.normal(size=n) * 10.0 ** rng.uniform(-8, 8, size=n)
        assert K._sum(a) == a.sum()
        assert SK.median(np.abs(a)) == np.median(np.abs(a))


def test_a_key_the_kernel_cannot_sum_as_numpy_does_is_left_to_numpy():
    # a plateau too long for one block of OpenBLAS's A.T @ A: _peak_time says so instead of answering
    t = np.arange(1200) / 200.0
    t = t - t[600]
    g = -np.maximum(np.abs(t) - 1.2, 0.0) * 50.0 + 0.1 * np.random.default_rng(7).normal(size=t.size)
    _, status = K._peak_time(t, g, 1.0, 500.0, 0.025, 0.0)
    assert status == K.NUMPY


def test_keys_the_kernel_leaves_are_read_by_the_numpy_path(monkeypatch):
    (a, k), = _calls("turnaround", "sloppy", 1, limit=1)[:1]
    with without_numba():
        slow = F.follow_keys(*a, **k)
    real = K.follow_loop

    def leaves_every_other(*args):
        T, dist, turn, status = real(*args)
        status[::2] = K.NUMPY
        T[::2] = np.nan
        dist[::2] = np.nan
        turn[::2] = not turn[0]
        return T, dist, turn, status

    monkeypatch.setattr(K, "follow_loop", leaves_every_other)
    fast = F.follow_keys(*a, **k)
    assert fast.kind == slow.kind
    np.testing.assert_allclose(fast.T, slow.T, rtol=0, atol=1e-9)
    np.testing.assert_allclose(fast.distance, slow.distance, rtol=0, atol=1e-9)


def test_key_directions_takes_the_first_of_repeated_arc_samples_as_np_unique_does():
    from retime.paths import MotionPath

    rng = np.random.default_rng(8)
    step = np.where(rng.random(400) < 0.3, 0.0, rng.random(400))  # holds: runs of equal arc
    screen = np.cumsum(rng.normal(size=(400, 2)), axis=0)
    arc = np.r_[0.0, np.cumsum(step[1:])]
    screen[1:][step[1:] == 0] += 0.5  # (a sample at a repeated arc that is not the first one's point)
    idx = np.array([20, 150, 300])
    reach = np.array([2.0, 0.5, 7.0])

    def reference(arc):
        au, first = np.unique(arc, return_index=True)
        pts = screen[first]
        s, L = arc[idx], float(arc[-1])

        def at(q):
            q = np.clip(q, 0.0, L)
            return np.column_stack([np.interp(q, au, pts[:, 0]), np.interp(q, au, pts[:, 1])])

        p = screen[idx]
        return F.unit(p - at(s - reach)), F.unit(at(s + reach) - p)

    for a in (arc, np.cumsum(rng.random(400)), arc[::-1].copy()):  # repeats, all distinct, not sorted
        got = F.key_directions(MotionPath(np.arange(400.0), np.zeros((400, 3)), screen, a, None), idx, reach)
        for g, w in zip(got, reference(a)):
            assert np.array_equal(g, w)
