"""Fast paths of auto's retime step against the plain numpy they replace, bit for bit.

Each speed-up keeps numpy's arithmetic; these compare it with the formula
it replaced on paths and takes like the ones a retiming sees.
"""

from __future__ import annotations

import numpy as np

import retime.features as FE
import retime.robust as RB
from retime.contour import Similarity, row_norms
from retime.paths import MotionPath, arc_length


def _paths(seed: int = 0):
    rng = np.random.default_rng(seed)
    for k in range(12):
        t = np.linspace(0, 1, int(rng.integers(50, 3000)))
        f = rng.uniform(1, 9, 3)
        p = np.column_stack([640 + 400 * np.sin(f[0] * t * 6.28), 360 + 250 * np.abs(np.cos(f[1] * t * 6.28))])
        p += rng.normal(0, 0.7 if k % 2 else 0.0, p.shape)
        if k % 3 == 0:
            p[len(p) // 3 : len(p) // 3 + 20] = p[len(p) // 3]  # a hold: repeated samples
        yield p


def test_curvature_features_as_the_per_cluster_argmin():
    for p in _paths():
        s = arc_length(p)
        theta_d = 0.04 * max(FE.path_size(p), 1e-12)
        ang = FE.bend_angles(p, s, theta_d)
        for theta_h in (np.deg2rad(135.0), np.deg2rad(170.0), np.deg2rad(179.9)):
            cand = ang < theta_h
            if not cand.any():
                continue
            edges = np.diff(np.concatenate([[0], cand.astype(np.int8), [0]]))
            starts, ends = np.nonzero(edges == 1)[0], np.nonzero(edges == -1)[0]
            want = np.array([a + int(np.argmin(ang[a:b])) for a, b in zip(starts, ends)], dtype=int)
            assert np.array_equal(FE._first_argmin_per_run(ang, cand, starts), want)
    ties = np.array([3.0, 1.0, 1.0, 9.0, 2.0, 2.0, 2.0, 9.0, 0.5])
    assert FE._first_argmin_per_run(ties, ties < 5, np.array([0, 4, 8])).tolist() == [1, 4, 8]


def test_unit_tangents_as_numpy_gradient():
    for p in _paths(1):
        g = np.gradient(p, axis=0)
        n = row_norms(g)[:, None]
        want = g / np.where(n > 0, n, 1.0)
        assert RB._unit_tangents(p).tobytes() == want.tobytes()
        assert RB._unit_tangents(p[:2]).tobytes() == (np.gradient(p[:2], axis=0) / row_norms(
            np.gradient(p[:2], axis=0))[:, None]).tobytes()


def test_similarity_as_matrix_product_plus_shift():
    rng = np.random.default_rng(2)
    for p in _paths(2):
        for tr in (Similarity.identity(), Similarity(1.3, 0.4, np.array([-12.5, 7.25])),
                   Similarity(0.7, -2.0, rng.normal(0, 100, 2))):
            want = np.asarray(p, dtype=np.float64) @ tr.matrix.T + tr.shift
            assert tr(p).tobytes() == want.tobytes()
    zeros = np.array([[-0.0, 0.0], [0.0, -0.0], [-0.0, -0.0], [-0.0, 5.0], [3.0, -0.0], [np.inf, 1.0], [1.0, np.nan]])
    for tr in (Similarity.identity(), Similarity(1.0, 0.0, np.array([-0.0, 0.0])), Similarity(1.0, 0.0, np.array([0.0, 2.0]))):
        for x in (zeros, zeros[:5]):
            with np.errstate(invalid="ignore"):
                assert tr(x).tobytes() == (x @ tr.matrix.T + tr.shift).tobytes(), (tr, x)
    assert np.array_equal(Similarity(2.0, 0.0, np.array([1.0, 2.0]))(np.array([1.0, 1.0])), [3.0, 4.0])


def test_distinct_arc_of_a_path_with_a_hold():
    for p in _paths(3):
        arc = arc_length(p)
        m = MotionPath(np.arange(len(p), dtype=float), np.zeros((len(p), 3)), p, arc, None)
        au, px, py = m.distinct_arc()
        vals, first = np.unique(arc, return_index=True)
        assert np.array_equal(au, vals) and np.array_equal(px, p[first, 0]) and np.array_equal(py, p[first, 1])
        assert px.flags.c_contiguous and py.flags.c_contiguous


def test_turning_points_kernel_as_numpy():
    from retime.jit import without_numba

    rng = np.random.default_rng(5)
    signals = [np.sin(np.linspace(0, 40, 5000)) * 300 + rng.normal(0, 0.7, 5000),
               np.round(np.cumsum(rng.normal(size=2000)), 0),  # plateaus
               np.repeat(rng.normal(size=400), 5), rng.normal(size=7), np.array([1.0, 1.0, 1.0, 2.0]),
               np.array([0.0, 2.0, np.nan, 1.0, 3.0, 0.0])]
    signals += [p[:, c] for p in _paths(4) for c in range(2)]
    for v in signals:
        for u in (0.0, 0.5, 3.0, 40.0):
            got = FE.turning_points(v, u)
            with without_numba():
                want = FE.turning_points(v, u)
            assert all(np.array_equal(g, w) and g.dtype == w.dtype for g, w in zip(got, want)), (v[:5], u)


def test_is_knot_as_isin():
    import retime.retime as RT

    rng = np.random.default_rng(6)
    for _ in range(500):
        knots = np.unique(np.round(rng.normal(size=int(rng.integers(0, 20))), 1))
        times = np.append(np.round(rng.normal(size=int(rng.integers(0, 30))), 1), [np.nan, -0.0, 0.0, np.inf])
        assert np.array_equal(RT._is_knot(times, knots), np.isin(times, knots))


def test_a_path_matched_again_gives_the_same_and_finds_its_features_once():
    import retime.correspondence as C
    from benchmarks.bench_retime import make_case
    from retime.paths import motion_path
    from retime.performance import Performance
    from retime.retime import RetimeOptions, retime_animation
    from retime.scene import Target

    scene, anim, vf, T, xy, n_uniform = make_case(n_keys=12, n_perf=1200)
    opts = RetimeOptions(samples=1200 - 12, method="auto")
    fresh = retime_animation(scene, anim, Target(0), Performance(T, xy), opts, view_factory=vf)
    mp = motion_path(scene, anim, Target(0), vf, opts.samples)
    calls = []
    orig = C.curvature_features
    C.curvature_features = lambda *a, **k: calls.append(1) or orig(*a, **k)
    try:
        again = [retime_animation(scene, anim, Target(0), Performance(T, xy), opts, view_factory=vf, motion=mp)
                 for _ in range(2)]
    finally:
        C.curvature_features = orig
    assert len(calls) == 1  # the second take against the same path reuses its features
    for r in again:
        assert [(p.motion, p.timing, p.kind, p.confidence) for p in r.correspondence.pairs] == [
            (p.motion, p.timing, p.kind, p.confidence) for p in fresh.correspondence.pairs]
        assert [k.new for k in r.keys] == [k.new for k in fresh.keys]


def test_bend_angles_kernel_as_numpy():
    from retime.jit import without_numba

    for p in _paths(7):
        s = arc_length(p)
        for theta_d in (0.5, 3.0, 0.04 * FE.path_size(p), 1e6):
            got = FE.bend_angles(p, s, theta_d)
            with without_numba():
                want = FE.bend_angles(p, s, theta_d)
            assert got.tobytes() == want.tobytes(), (p.shape, theta_d)


def test_one_key_direction_as_key_directions():
    # the one-key, one-side direction of the ends' reading on Python floats: key_directions' very bits (the signs
    # of zeros too), near the ends (reach clipped), over a hold, with reaches from tiny to the whole path
    from retime.follow import key_direction, key_directions

    rng = np.random.default_rng(5)
    for p in _paths(4):
        arc = arc_length(p)
        m = MotionPath(np.arange(len(p), dtype=float), np.zeros((len(p), 3)), p, arc, None)
        for i in [0, 1, len(p) // 3 + 5, len(p) - 1, *rng.integers(0, len(p), 20).tolist()]:
            for reach in (1e-9, 0.3, 7.0, float(arc[-1]) * 2):
                t_in, t_out = key_directions(m, np.array([i]), np.array([reach]))
                for arrive, want in ((True, t_in[0]), (False, t_out[0])):
                    got = key_direction(m, i, reach, arrive)
                    assert np.array_equal(got.view(np.int64), want.view(np.int64)), (i, reach, arrive)


def test_world_points_of_a_translated_node_as_offset_plus_translation():
    # the first step of world_points adds the translation to the target's offset on every row: the same sums as
    # over the broadcast offset (-0.0 included: 0.0 + -0.0 is 0.0), for an animated and a still translation
    from retime.curves import Curve, Interp
    from retime.scene import Animation, Channel, Node, Scene, Target

    rng = np.random.default_rng(6)
    t = np.linspace(0.0, 2.0, 9)
    vals = rng.normal(size=(9, 3))
    vals[2] = -0.0
    scene = Scene([Node("a"), Node("b", translation=np.array([1.5, -0.0, 2.0]))],
                  [Animation("x", [Channel(0, "translation", Curve.from_keys(t, vals, Interp.BEZIER))])])
    q = np.linspace(-0.5, 2.5, 301)
    for node in (0, 1):
        for offset in (np.zeros(3), np.array([0.25, -1.0, 3.0])):
            got = scene.world_points(Target(node, offset=offset), q, scene.animations[0])
            tr = scene.animations[0].channels[0].curve.evaluate(q) if node == 0 else scene.nodes[1].translation[None, :]
            want = np.broadcast_to(offset, (q.shape[0], 3)) + tr
            assert got.shape == want.shape and np.array_equal(got.view(np.int64), want.view(np.int64))
