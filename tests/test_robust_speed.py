"""The shortcuts behind a faster ``auto`` give exactly what the plain computations give.

The one-pass replacements of ``np.unique``, ``np.ptp`` and ``np.linalg.norm``
(:mod:`retime.contour`), the compiled hysteresis of the min-max features
against its Python loop, and the alignments :func:`retime.robust.robust_match`
keeps per similarity (a repeated alignment must return what a fresh one does).
"""

from __future__ import annotations

import numpy as np
import pytest

from retime.contour import Similarity, extent, row_norms, unique_sorted
from retime.features import _hysteresis, minmax_features, turning_points
from retime.jit import numba_available, without_numba
from retime.paths import arc_length
from retime.robust import _Prepared, _robust_match, refine_match, robust_match


def _wobbly(rng: np.random.Generator, n: int = 3000) -> np.ndarray:
    t = np.linspace(0.0, 4 * np.pi, n)
    p = np.column_stack([120 * t, 80 * np.sin(t) + 30 * np.sin(3.1 * t)])
    return p + rng.normal(0.0, 1.5, size=p.shape)


@pytest.mark.parametrize("seed", range(4))
def test_unique_sorted_is_np_unique(seed: int) -> None:
    rng = np.random.default_rng(seed)
    p = _wobbly(rng)
    p[100:140] = p[100]  # a still stretch: repeated arc values
    arc = arc_length(p)
    for a in (arc, np.repeat(arc, 3), np.zeros(7), arc[:1], np.array([0.0, 0.0, 1.0, 1.0, 2.0])):
        u1, f1 = np.unique(a, return_index=True)
        u2, f2 = unique_sorted(a)
        assert np.array_equal(u1, u2) and np.array_equal(f1, f2)
    # not sorted: np.unique's answer all the same
    a = rng.normal(size=50)
    u1, f1 = np.unique(a, return_index=True)
    u2, f2 = unique_sorted(a)
    assert np.array_equal(u1, u2) and np.array_equal(f1, f2)


@pytest.mark.parametrize("seed", range(4))
def test_extent_and_row_norms_are_bit_identical(seed: int) -> None:
    rng = np.random.default_rng(seed)
    for p in (_wobbly(rng), rng.normal(size=(500, 2)) * 1e4, rng.normal(size=(200, 3))):
        assert np.array_equal(extent(p), np.ptp(p, axis=0))
        assert np.array_equal(row_norms(p - p[7]), np.linalg.norm(p - p[7], axis=1))


@pytest.mark.skipif(not numba_available(), reason="compares the compiled loop with the Python one")
@pytest.mark.parametrize("seed", range(6))
def test_turning_points_compiled_equals_python(seed: int) -> None:
    rng = np.random.default_rng(seed)
    p = _wobbly(rng, 5000)
    for u in (0.5, 3.0, 25.0):
        for c in range(2):
            got = turning_points(p[:, c], u)
            with without_numba():
                ref = turning_points(p[:, c], u)
            assert np.array_equal(got[0], ref[0]) and np.array_equal(got[1], ref[1])
            assert got[0].dtype == ref[0].dtype and got[1].dtype == ref[1].dtype
        assert len(minmax_features(p, arc_length(p), u)) > 0
    vals = p[::37, 1]
    ki, km = _hysteresis(vals, 3.0)
    assert ki.dtype == np.int64 and km.dtype == bool


def test_turning_points_finds_a_zigzag() -> None:
    v = np.array([0.0, 5.0, 10.0, 4.0, -3.0, 2.0, 9.0, 8.9, 9.5, 1.0, 0.0])
    idx, is_max = turning_points(v, 2.0)
    assert idx.tolist() == [2, 4, 8] and is_max.tolist() == [True, False, True]


def _pair(seed: int):
    rng = np.random.default_rng(seed)
    t = np.linspace(0, 1, 600)
    motion = np.column_stack([400 * t, 150 * np.sin(2 * np.pi * t) + 40 * np.sin(9 * t)])
    tr = Similarity(1.3, 0.4, np.array([20.0, -30.0]))
    s = np.linspace(-0.08, 1.1, 900)  # runs long at both ends
    sketch = tr(np.column_stack([400 * s, 150 * np.sin(2 * np.pi * s) + 40 * np.sin(9 * s)]))
    sketch = sketch + rng.normal(0, 1.0, size=sketch.shape)
    return motion, arc_length(motion), sketch, arc_length(sketch)


@pytest.mark.parametrize("seed", range(2))
def test_kept_alignments_change_nothing(seed: int) -> None:
    M, aM, S, aS = _pair(seed)
    dm = robust_match(M, aM, S, aS, n=200)
    prep = _Prepared(M, aM, S, aS, 200, 0.004)
    first = _robust_match(prep, transform=dm.transform)
    again = _robust_match(prep, transform=Similarity(dm.transform.scale, dm.transform.angle, dm.transform.shift.copy()))
    assert again is first  # the same similarity, bit for bit: kept
    fresh = robust_match(M, aM, S, aS, n=200, transform=dm.transform)
    for a, b in ((first, fresh), (dm, robust_match(M, aM, S, aS, n=200))):
        assert np.array_equal(a.s_timing, b.s_timing) and np.array_equal(a.residual, b.residual)
        assert a.cost == b.cost
    # another similarity is aligned anew
    other = _robust_match(prep, transform=Similarity(dm.transform.scale * 1.01, dm.transform.angle, dm.transform.shift))
    assert other is not first and not np.array_equal(other.s_timing, first.s_timing)
    ref = refine_match(dm, M, aM, S, aS, n=300)
    assert ref.s_motion.shape == (300,) and np.median(ref.residual) < 0.02


def _two_step(M, aM, S, aS, n, n_detail, raw=None):
    dm = robust_match(M, aM, S, aS, n=n)
    return refine_match(dm, M, aM, S, aS, n=n_detail, raw=raw)


@pytest.mark.parametrize("seed", range(3))
def test_match_and_refine_equals_the_two_steps(seed: int) -> None:
    from retime.robust import match_and_refine

    rng = np.random.default_rng(seed)
    M, aM, S, aS = _pair(seed)  # rotated, scaled, long: the search decides
    # drawn over the path, a little noise: the take as drawn decides
    t = np.linspace(0, 1, 1500) ** 1.2
    C = np.column_stack([400 * t, 150 * np.sin(2 * np.pi * t) + 40 * np.sin(9 * t)]) + rng.normal(0, 0.05, (1500, 2))
    for S_, aS_, drawn in ((S, aS, False), (C, arc_length(C), True)):
        ref = _two_step(M, aM, S_, aS_, 200, 300)
        got = match_and_refine(M, aM, S_, aS_, n=200, n_detail=300)
        assert np.array_equal(got.s_timing, ref.s_timing) and np.array_equal(got.residual, ref.residual)
        assert got.cost == ref.cost
        assert got.transform.scale == ref.transform.scale and got.transform.angle == ref.transform.angle
        assert np.array_equal(got.transform.shift, ref.transform.shift)
        is_identity = got.transform.scale == 1.0 and got.transform.angle == 0.0 and not np.any(got.transform.shift)
        assert is_identity == drawn


def _resample_reference(points, arc, n):
    # resample_by_arc as it was: np.unique, then np.interp on each (strided) column
    p = np.asarray(points, dtype=np.float64)
    a = np.asarray(arc, dtype=np.float64)
    s = np.linspace(0.0, float(a[-1]), n)
    au, first = np.unique(a, return_index=True)
    pu = p[first]
    if au.shape[0] == 1:
        return np.repeat(pu, n, axis=0), s
    out = np.column_stack([np.interp(s, au, pu[:, k]) for k in range(p.shape[1])])
    out[-1] = p[-1]
    return out, s


def _bend_reference(p, s, theta_d):
    # bend_angles as it was
    n = p.shape[0]
    out = np.full(n, np.pi)
    su, first = np.unique(s, return_index=True)
    pu = p[first]
    back = np.column_stack([np.interp(s - theta_d, su, pu[:, 0]), np.interp(s - theta_d, su, pu[:, 1])])
    fwd = np.column_stack([np.interp(s + theta_d, su, pu[:, 0]), np.interp(s + theta_d, su, pu[:, 1])])
    a, b = back - p, fwd - p
    na, nb = np.linalg.norm(a, axis=1), np.linalg.norm(b, axis=1)
    ok = (s - theta_d >= 0) & (s + theta_d <= s[-1]) & (na > 1e-12 * theta_d) & (nb > 1e-12 * theta_d)
    out[ok] = np.arccos(np.clip(np.einsum("ij,ij->i", a[ok], b[ok]) / (na[ok] * nb[ok]), -1.0, 1.0))
    return out


@pytest.mark.parametrize("seed", range(4))
def test_arc_table_and_bend_angles_are_bit_identical(seed: int) -> None:
    from retime.contour import ArcTable, resample_by_arc
    from retime.features import bend_angles, path_size

    rng = np.random.default_rng(seed)
    p = _wobbly(rng)
    p[200:260] = p[200]  # a still stretch
    p3 = np.column_stack([p, rng.normal(size=p.shape[0])])
    for pts in (p, p3, p[:1].repeat(5, axis=0)):
        arc = arc_length(pts)
        table = ArcTable(pts, arc)
        for n in (2, 64, 777, 5000):
            ref = _resample_reference(pts, arc, n)
            for got in (table.resample(n), resample_by_arc(pts, arc, n)):
                assert np.array_equal(got[0], ref[0]) and np.array_equal(got[1], ref[1])
    arc = arc_length(p)
    for rel in (0.005, 0.04, 0.3):
        d = rel * path_size(p)
        assert np.array_equal(bend_angles(p, arc, d), _bend_reference(p, arc, d))
    # a path that doubles back on itself: the bend is excluded in two runs, not one
    q = np.concatenate([p[:500], p[500:0:-1]])
    aq = arc_length(q)
    assert np.array_equal(bend_angles(q, aq, 2.0), _bend_reference(q, aq, 2.0))


@pytest.mark.parametrize("seed", range(3))
def test_fits_that_join_a_converged_one_end_where_it_did(seed: int, monkeypatch: pytest.MonkeyPatch) -> None:
    import retime.robust as RB

    M, aM, S, aS = _pair(seed)
    joined = robust_match(M, aM, S, aS, n=200)
    monkeypatch.setattr(RB, "_JOIN", 0.0)  # every fit runs to its own convergence
    alone = robust_match(M, aM, S, aS, n=200)
    size = float(np.linalg.norm(np.ptp(M, axis=0)))
    assert abs(np.log(joined.transform.scale / alone.transform.scale)) < 1e-3
    assert abs(joined.transform.angle - alone.transform.angle) < 1e-3
    assert np.max(np.abs(joined.s_timing - alone.s_timing)) < 2e-3 * size
    assert abs(np.median(joined.residual) - np.median(alone.residual)) < 1e-4


@pytest.mark.skipif(not numba_available(), reason="compares the compiled kernel with numpy")
@pytest.mark.parametrize("seed", range(4))
def test_first_visit_compiled_equals_numpy(seed: int) -> None:
    from retime.alignment import first_visit as _first_visit

    rng = np.random.default_rng(seed)
    t = np.linspace(0, 6 * np.pi, 900)
    X = np.column_stack([np.cos(t), np.sin(t)]) * (1 + 0.1 * t)[:, None] + rng.normal(0, 0.01, (900, 2))
    for p, r in ((X[0], 0.3), (X[450], 0.05), (np.array([9.0, 9.0]), 0.1), (np.array([1.0, 0.0]), 2.0), (X[-1], 0.0)):
        for Y in (X, X[::-1]):
            got = _first_visit(Y, p, r)
            with without_numba():
                ref = _first_visit(Y, p, r)
            assert got.dtype == ref.dtype and np.array_equal(got, ref)
    ok = _first_visit(X, X[0], 0.3)
    assert ok[0] and not ok[-1]  # the first of three passes near the start only
