"""The dynamic programs and the geometry under them: optimal, engine-independent, one byte per cell."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from retime.contour import (
    Similarity,
    align_endpoints,
    contour_dp,
    index_at_arc,
    mean_match,
    procrustes,
    resample_by_arc,
)
from retime.errors import CorrespondenceError
from retime.paths import arc_length
from retime.alignment import slope_dp


def brute_contour(M, T):
    """The paper's program written out plainly (tiny sizes)."""
    n, m = len(M), len(T)
    D = np.full((n, m), np.inf)
    D[0, 0] = 0.0
    for i in range(n):
        for j in range(m):
            if i == 0 and j == 0:
                continue
            best = np.inf
            for di, dj in ((1, 1), (1, 0), (0, 1)):
                a, b = i - di, j - dj
                if a >= 0 and b >= 0:
                    step = (M[i] - T[j]) - (M[a] - T[b])
                    best = min(best, D[a, b] + float(step @ step))
            D[i, j] = best
    return D[-1, -1]


@settings(max_examples=40, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), n=st.integers(2, 12), m=st.integers(2, 12))
def test_contour_dp_is_optimal_and_engines_agree(seed, n, m):
    rng = np.random.default_rng(seed)
    M = np.cumsum(rng.normal(size=(n, 2)), axis=0)
    T = np.cumsum(rng.normal(size=(m, 2)), axis=0)
    p1, c1 = contour_dp(M, T, engine="numba")
    p2, c2 = contour_dp(M, T, engine="numpy")
    assert c1 == pytest.approx(brute_contour(M, T), rel=1e-9, abs=1e-9)
    assert c2 == pytest.approx(c1, rel=1e-9, abs=1e-9)
    for p in (p1, p2):
        assert p[0].tolist() == [0, 0] and p[-1].tolist() == [n - 1, m - 1]
        steps = np.diff(p, axis=0)
        assert set(map(tuple, steps.tolist())) <= {(1, 1), (1, 0), (0, 1)}
        # the path's own cost is the optimum
        cost = sum(float(d @ d) for d in np.diff(M[p[:, 0]] - T[p[:, 1]], axis=0))
        assert cost == pytest.approx(c1, rel=1e-9, abs=1e-9)


def test_contour_dp_table_is_one_byte_per_cell(monkeypatch):
    seen = {}
    real_empty = np.empty

    def spy(shape, dtype=float, *a, **k):
        arr = real_empty(shape, dtype, *a, **k)
        if isinstance(shape, tuple) and len(shape) == 2 and shape[0] * shape[1] >= 300 * 400:
            seen["table"] = arr
        return arr

    import retime.contour as rc

    monkeypatch.setattr(rc.np, "empty", spy)
    contour_dp(np.random.default_rng(0).normal(size=(300, 2)), np.random.default_rng(1).normal(size=(400, 2)))
    assert seen["table"].dtype.itemsize == 1 and seen["table"].shape == (300, 400)


def test_contour_dp_follows_a_wobbly_copy():
    """Resampled at equal arc steps (as the method does), a wobbly copy is matched point to point."""
    s = np.linspace(0, 1, 4000)
    curve = np.column_stack([s * 300, 80 * np.sin(6 * s)])
    M, _ = resample_by_arc(curve, arc_length(curve), 200)
    rng = np.random.default_rng(2)
    copy = curve + np.column_stack([0 * s, 3 * np.sin(40 * s + rng.uniform(0, 6))])
    # equal steps on both: the copy gets as many samples as its (wobble-lengthened) arc needs
    T, _ = resample_by_arc(copy, arc_length(copy), int(round(200 * arc_length(copy)[-1] / arc_length(curve)[-1])))
    path, _ = contour_dp(M, T)
    jm = mean_match(path, 200)
    # each motion sample matched to the copy's sample nearest to it
    near = np.array([np.argmin(np.linalg.norm(T - p, axis=1)) for p in M])
    assert np.median(np.abs(jm - near)) <= 2.0 and np.max(np.abs(jm - near)) <= 8


def test_contour_dp_errors():
    with pytest.raises(CorrespondenceError, match="at least 2"):
        contour_dp(np.zeros((1, 2)), np.zeros((5, 2)))
    with pytest.raises(CorrespondenceError, match=r"\(n, 2\)"):
        contour_dp(np.zeros((4, 3)), np.zeros((5, 2)))
    with pytest.raises(CorrespondenceError, match="engine"):
        contour_dp(np.zeros((4, 2)), np.zeros((5, 2)), engine="gpu")


@settings(max_examples=30, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), n=st.integers(3, 30), m=st.integers(3, 45), k=st.integers(2, 3))
def test_slope_dp_engines_agree_and_respect_the_slope(seed, n, m, k):
    import retime.alignment as rb

    rng = np.random.default_rng(seed)
    C = rng.random((n, m))
    start_ok = rng.random(m) < 0.4
    end_ok = rng.random(m) < 0.4
    start_ok[0] = end_ok[-1] = True
    try:
        p1, c1 = slope_dp(C, start_ok, end_ok, k)
    except CorrespondenceError:
        p1 = None
    from retime.jit import without_numba

    with without_numba():  # the numpy rows
        try:
            p2, c2 = slope_dp(C, start_ok, end_ok, k)
        except CorrespondenceError:
            p2 = None
    assert (p1 is None) == (p2 is None)
    if p1 is None:  # no path within the slope limit: both engines say so
        return
    assert c1 == pytest.approx(c2, rel=1e-12)
    for p in (p1, p2):
        assert p[0, 0] == 0 and p[-1, 0] == n - 1 and start_ok[p[0, 1]] and end_ok[p[-1, 1]]
        d = np.diff(p, axis=0)
        assert np.all(d >= 0) and np.all(d.sum(axis=1) >= 1)
        assert C[p[:, 0], p[:, 1]].sum() == pytest.approx(c1, rel=1e-12)
        # a run of pure row or column moves is at most k-1 long (slope within [1/k, k])
        for axis in (0, 1):
            run = 0
            for step in d:
                run = run + 1 if step[axis] == 0 else 0
                assert run <= k - 1


@settings(max_examples=50, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), mirror=st.booleans())
def test_procrustes_recovers_similarity_and_never_reflects(seed, mirror):
    rng = np.random.default_rng(seed)
    A = rng.normal(size=(30, 2)) * 50
    tr = Similarity(float(rng.uniform(0.3, 3)), float(rng.uniform(-np.pi, np.pi)), rng.normal(size=2) * 100)
    B = tr(A)
    if mirror:
        B = B * [1, -1]
    fit = procrustes(A, B)
    assert fit.scale > 0 and np.linalg.det(fit.matrix) > 0
    if not mirror:
        np.testing.assert_allclose(fit(A), B, atol=1e-8 * np.abs(B).max())
        assert fit.scale == pytest.approx(tr.scale)


def test_align_endpoints_and_resampling():
    P = np.array([[0.0, 0], [1, 0], [1, 1], [3, 1]])
    Q, s = resample_by_arc(P, arc_length(P), 9)
    np.testing.assert_allclose(np.diff(arc_length(Q)), 0.5, atol=1e-12)
    np.testing.assert_allclose(s, np.linspace(0, 4, 9))
    tr = align_endpoints(P, P * 2 + 5)
    np.testing.assert_allclose(tr(P[[0, -1]]), (P * 2 + 5)[[0, -1]], atol=1e-12)
    arc = np.array([0, 1, 1, 1, 2, 3.0])
    assert index_at_arc(arc, np.array([1.0]), "first")[0] == 1
    assert index_at_arc(arc, np.array([1.0]), "last")[0] == 3
    assert index_at_arc(arc, np.array([2.4]))[0] == 4


def test_cost_matrix_engines_agree():
    import retime.alignment as rb

    rng = np.random.default_rng(3)
    M, X = rng.normal(size=(30, 2)) * 100, rng.normal(size=(45, 2)) * 100
    tM, tX = rng.normal(size=(30, 2)), rng.normal(size=(45, 2))
    a = rb.cost_matrix(M, X, tM, tX, 1e-4, 0.02)
    from retime.jit import without_numba

    with without_numba():  # the numpy fallback
        b = rb.cost_matrix(M, X, tM, tX, 1e-4, 0.02)
    np.testing.assert_allclose(a, b, rtol=1e-12, atol=1e-12)


def _traces(rng: np.random.Generator, count: int):
    """Curves and takes of them as robust_match aligns them: retimed, noisy, still in places, on a coarse grid."""
    for trial in range(count):
        n, m = int(rng.integers(3, 260)), int(rng.integers(3, 260))
        kind = trial % 5
        if kind == 0:
            M, X = rng.normal(size=(n, 2)) * 100, rng.normal(size=(m, 2)) * 100
        else:
            u = np.linspace(0, 1, n)
            v = np.sort(rng.uniform(0, 1, m)) if kind == 2 else np.linspace(0, 1, m)
            f = lambda t: np.column_stack([np.cos(7 * t) * 300 + 100 * t, np.sin(5 * t) * 200])  # noqa: E731
            M, X = f(u), f(v) + rng.normal(size=(m, 2)) * (20.0 if kind == 3 else 0.1)
            if kind == 4:
                X[: m // 3] = X[0]  # the pen still for a while: no tangent there
                M, X = np.round(M / 50) * 50, np.round(X / 50) * 50  # equal costs everywhere
        with np.errstate(invalid="ignore"):  # (no tangent where the points repeat: 0/0, then 0)
            tM, tX = [np.nan_to_num(g / np.linalg.norm(g, axis=1, keepdims=True)) for g in
                      (np.gradient(M, axis=0), np.gradient(X, axis=0))]
        start_ok = rng.random(m) < rng.choice([0.05, 0.3, 1.0])
        end_ok = rng.random(m) < rng.choice([0.05, 0.3, 1.0])
        start_ok[0] = end_ok[-1] = True
        yield M, X, tM, tX, 1.0 / float(rng.uniform(100, 1000)) ** 2, float(rng.choice([0.0, 0.02, 0.5])), \
            start_ok, end_ok, int(rng.choice([2, 3, 3, 4]))


def test_slope_dp_points_is_slope_dp_over_the_cost_table_exactly():
    # the pruned program (only the cells a path no dearer than a beam's passes through) gives the very path and
    # cost of the whole table's: every comparison along the best path is the one the table makes
    pytest.importorskip("numba")
    from retime.alignment import cost_matrix, slope_dp_points

    rng = np.random.default_rng(11)
    found = 0
    for M, X, tM, tX, a, w, start_ok, end_ok, k in _traces(rng, 300):
        try:
            p1, c1 = slope_dp_points(M, X, tM, tX, a, w, start_ok, end_ok, k)
        except CorrespondenceError:
            p1 = c1 = None
        try:
            p2, c2 = slope_dp(cost_matrix(M, X, tM, tX, a, w), start_ok, end_ok, k)
        except CorrespondenceError:
            p2 = c2 = None
        assert (p1 is None) == (p2 is None)
        if p1 is not None:
            found += 1
            assert c1 == c2
            np.testing.assert_array_equal(p1, p2)
    assert found > 100


def test_refine_end_keeps_a_take_that_begins_on_the_start_where_the_path_comes_back_past_it():
    # a path that starts at the origin heading +x, loops back and passes 13 px beside its start heading +x again
    # (Hypothesis, test_performed_timing_is_recovered seed 13361): a take traced exactly starts on the start's
    # normal line, not before it, so its first crossing of that line is the return pass; the match was cut
    # there, and every key came out 265 ms early
    from retime.alignment import refine_end

    s = np.linspace(0.0, 2.0 * np.pi, 30)
    X = np.column_stack([10.0 * np.sin(s) - 3.0 * s, 6.5 * (1.0 - np.cos(0.5 * s))])  # out +x, back, 13 px aside
    X = np.vstack([X, X[-1] + np.outer(np.arange(1, 400), [3.0, 0.0])])               # then on along +x
    size = 600.0
    tangent = X[4] - X[0]
    assert refine_end(X, X[0], tangent, 0.0, 40, size) == 0.0
    # a take that starts a little before the start does cross it, and is cut where it does
    lead = np.vstack([X[0] - np.outer(np.arange(5, 0, -1), [2.0, 0.0]), X])
    assert refine_end(lead, X[0], tangent, 0.0, 40, size) == pytest.approx(5.0)
    # the same at the end, reversed: a take that stops on the end, whose path passed the end's normal line
    # just before, keeps its own end
    R = X[::-1].copy()
    m = R.shape[0]
    assert refine_end(R, R[-1], R[-1] - R[-5], float(m - 1), 40, size) == float(m - 1)
