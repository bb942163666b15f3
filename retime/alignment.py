"""The slope-constrained alignment of two sampled curves: the cost table, its dynamic program and the
projection that refines a matched index onto a polyline.

:func:`retime.robust.robust_match` aligns the motion path with the take
through these: :func:`cost_matrix` (squared distance plus a tangent term),
:func:`slope_dp` over a table and :func:`slope_dp_points` (the same path
and cost, the table never built where numba computes the cost on the
cells a path can reach), and :func:`project_local`; and the ends of a
match: :func:`refine_end` (where the take crosses the normal at the
path's end) and :func:`first_visit` (the take's first visit near an end).
Each kernel is compiled (:mod:`retime.slope_kernels`, through
:mod:`retime.jit`) and has a numpy fallback that gives the same result.
"""

from __future__ import annotations

from typing import Callable

import numpy as np

from retime.contour import row_norms
from retime.errors import CorrespondenceError
from retime.jit import compiled, njit_cached

_INF = np.inf


def _cost_kernel(two_d: bool) -> Callable | None:
    """The compiled cost kernel for 2-D points (unrolled) or points of any dimension; None without numba."""
    return compiled(_build_cost_kernel, two_d)


def _build_cost_kernel(two_d: bool) -> Callable:
    if two_d:

        @njit_cached
        def kern(M, X, tM, tX, a, w):  # pragma: no cover - compiled
            n, m = M.shape[0], X.shape[0]
            C = np.empty((n, m))
            for i in range(n):
                mx, my, tx, ty = M[i, 0], M[i, 1], tM[i, 0], tM[i, 1]
                for j in range(m):
                    dx = mx - X[j, 0]
                    dy = my - X[j, 1]
                    C[i, j] = (dx * dx + dy * dy) * a + w * (1.0 - tx * tX[j, 0] - ty * tX[j, 1])
            return C

    else:

        @njit_cached
        def kern(M, X, tM, tX, a, w):  # pragma: no cover - compiled
            n, m, d = M.shape[0], X.shape[0], M.shape[1]
            C = np.empty((n, m))
            for i in range(n):
                for j in range(m):
                    d2 = 0.0
                    dot = 0.0
                    for k in range(d):
                        e = M[i, k] - X[j, k]
                        d2 += e * e
                        dot += tM[i, k] * tX[j, k]
                    C[i, j] = d2 * a + w * (1.0 - dot)
            return C

    return kern


def cost_matrix(M: np.ndarray, X: np.ndarray, tM: np.ndarray, tX: np.ndarray, inv_size2: float,
                tangent_weight: float) -> np.ndarray:
    """Alignment cost of every (motion, sketch) sample pair.

    ``C[i, j] = ‖M_i − X_j‖² · inv_size2 + tangent_weight · (1 − tM_i · tX_j)``.

    Parameters
    ----------
    M, X : ndarray, shapes (n, 2), (m, 2)
        Motion samples and aligned sketch samples, pixels.
    tM, tX : ndarray, shapes (n, 2), (m, 2)
        Their unit tangents.
    inv_size2 : float
        ``1 / size²`` with ``size`` the motion path's size, 1/pixels².
    tangent_weight : float

    Returns
    -------
    ndarray, shape (n, m)

    Notes
    -----
    Points of another dimension than 2 (a 3-D take against the world path)
    go to a kernel over any dimension; the 2-D kernel is unchanged.
    """
    kern = _cost_kernel(M.shape[1] == 2)
    if kern:
        return kern(np.ascontiguousarray(M), np.ascontiguousarray(X), np.ascontiguousarray(tM),
                    np.ascontiguousarray(tX), float(inv_size2), float(tangent_weight))
    d2 = ((M[:, None, :] - X[None, :, :]) ** 2).sum(axis=2) * inv_size2
    return d2 + tangent_weight * (1.0 - tM @ tX.T)


def _slope_kernel() -> tuple[Callable, Callable, Callable] | None:
    """The numba kernels of :func:`slope_dp`: ``(fill, trace, fill_points)`` (None without numba: numpy rows).

    ``fill(C, start_ok, end_ok, K, back)`` fills the table and returns its
    last row; it visits only the band of cells that a path from a start
    column to an end column can pass through at that slope limit (every
    other cell is either unreachable from the start or cannot reach the
    end, so the result is the same as over the whole table, at a fraction
    of the cost).  ``trace(back, j)`` walks the back pointers from the last
    row's column ``j``.  ``fill_points(M, X, tM, tX, a, w, start_ok, end_ok,
    K, back)`` is ``fill`` over :func:`cost_matrix`'s cost of 2-D points,
    computed a few rows at a time, never as a whole table, and only on the
    cells a path no dearer than a first (beam) pass's can pass through: the
    same least cost at the same first end column and the same back pointers
    along its path (the other cells of its last row may read inf, and back
    pointers off that path are not written).
    """
    return compiled(_build_slope_kernel)


def _build_slope_kernel() -> tuple[Callable, Callable, Callable]:
    from retime import slope_kernels as k

    return k.fill, k.trace, k.fill_points


def slope_dp(C: np.ndarray, start_ok: np.ndarray, end_ok: np.ndarray, max_slope: int = 3) -> tuple[np.ndarray, float]:
    """Slope-constrained alignment with an open start and end on the columns.

    Every step advances both indices: (1, k) or (k, 1) for ``1 <= k <= max_slope``,
    paying the cost of every cell it passes through, so a path's local slope
    stays within ``[1/max_slope, max_slope]``.

    Parameters
    ----------
    C : ndarray, shape (n, m)
        Non-negative cell costs; rows are the motion path, columns the sketch.
    start_ok, end_ok : ndarray of bool, shape (m,)
        Columns where the match may begin (row 0) and end (row n − 1).
    max_slope : int

    Returns
    -------
    path : ndarray of int, shape (k, 2)
        Every cell visited, in order, from row 0 to row n − 1.
    cost : float
        Total cost of the path.

    Raises
    ------
    CorrespondenceError
        No path satisfies the constraints (the sketch is too short or too
        long for the motion path at that slope).
    """
    n, m = C.shape
    K = int(max_slope)
    kern = _slope_kernel()
    if kern is not None:
        fill, trace = kern[0], kern[1]
        back = np.zeros((n, m), dtype=np.uint8)
        end_ok = np.asarray(end_ok, dtype=np.bool_)
        last_row = fill(np.ascontiguousarray(C, dtype=np.float64), np.asarray(start_ok, dtype=np.bool_), end_ok, K,
                        back)
        last = np.where(end_ok, last_row, _INF)
        j = int(np.argmin(last))
        if not np.isfinite(last[j]):
            return _slope_trace(back, last)  # raises
        return trace(back, j), float(last[j])
    D = np.full((n, m), _INF)
    back = np.zeros((n, m), dtype=np.uint8)  # 0: (1,1); 2k-3: (1,k); 2k-2: (k,1)
    D[0] = np.where(start_ok, C[0], _INF)
    rowcum = np.concatenate([np.zeros((n, 1)), np.cumsum(C, axis=1)], axis=1)  # rowcum[i, j] = sum C[i, :j]
    colcum = np.concatenate([np.zeros((1, m)), np.cumsum(C, axis=0)], axis=0)  # colcum[i, j] = sum C[:i, j]
    for i in range(1, n):
        best = np.full(m, _INF)
        arg = np.zeros(m, dtype=np.uint8)
        best[1:] = D[i - 1, :-1]
        for k in range(2, K + 1):
            if k < m:
                # (1, k): from (i-1, j-k) through (i, j-k+1 .. j-1)
                cand = D[i - 1, : m - k] + (rowcum[i, k - 1 + 1 : m] - rowcum[i, 1 : m - k + 1])
                sl = slice(k, m)
                better = cand < best[sl]
                best[sl] = np.where(better, cand, best[sl])
                arg[sl] = np.where(better, 2 * k - 3, arg[sl])
            if k <= i:
                # (k, 1): from (i-k, j-1) through (i-k+1 .. i-1, j)
                cand = D[i - k, :-1] + (colcum[i, 1:] - colcum[i - k + 1, 1:])
                better = cand < best[1:]
                best[1:] = np.where(better, cand, best[1:])
                arg[1:] = np.where(better, 2 * k - 2, arg[1:])
        D[i] = best + C[i]
        back[i] = arg
    return _slope_trace(back, np.where(end_ok, D[n - 1], _INF))


def slope_dp_points(M: np.ndarray, X: np.ndarray, tM: np.ndarray, tX: np.ndarray, inv_size2: float,
                     tangent_weight: float, start_ok: np.ndarray, end_ok: np.ndarray,
                     max_slope: int = 3) -> tuple[np.ndarray, float]:
    """:func:`slope_dp` over :func:`cost_matrix` ``(M, X, tM, tX, inv_size2, tangent_weight)``.

    The same path and cost; with numba and 2-D points the cost is computed
    inside the dynamic program, on the cells a path no dearer than the best
    can pass through only (a first pass along a beam bounds that cost), and
    no ``n × m`` cost table is built.

    Parameters
    ----------
    M, X, tM, tX, inv_size2, tangent_weight
        As for :func:`cost_matrix`.
    start_ok, end_ok, max_slope
        As for :func:`slope_dp`.

    Returns
    -------
    path : ndarray of int, shape (k, 2)
    cost : float

    Raises
    ------
    CorrespondenceError
        No path satisfies the constraints.
    """
    kern = _slope_kernel() if M.shape[1] == 2 else None
    if kern is None:
        return slope_dp(cost_matrix(M, X, tM, tX, inv_size2, tangent_weight), start_ok, end_ok, max_slope)
    _, trace, fill_points = kern
    n, m = M.shape[0], X.shape[0]
    back = np.empty((n, m), dtype=np.uint8)  # (trace reads only the cells of the path, which fill_points writes)
    end_ok = np.asarray(end_ok, dtype=np.bool_)
    last_row = fill_points(np.ascontiguousarray(M, dtype=np.float64), np.ascontiguousarray(X, dtype=np.float64),
                           np.ascontiguousarray(tM, dtype=np.float64), np.ascontiguousarray(tX, dtype=np.float64),
                           float(inv_size2), float(tangent_weight), np.asarray(start_ok, dtype=np.bool_), end_ok,
                           int(max_slope), back)
    last = np.where(end_ok, last_row, _INF)
    j = int(np.argmin(last))
    if not np.isfinite(last[j]):
        return _slope_trace(back, last)  # raises
    return trace(back, j), float(last[j])


def _slope_trace(back: np.ndarray, last: np.ndarray) -> tuple[np.ndarray, float]:
    n = back.shape[0]
    j = int(np.argmin(last))
    if not np.isfinite(last[j]):
        raise CorrespondenceError(
            "the sketch cannot be aligned with the motion path within the slope limit; "
            "trace the whole path once, at a roughly even pace"
        )
    cost = float(last[j])
    i = n - 1
    cells = [(i, j)]
    while i > 0:
        a = int(back[i, j])
        if a == 0:
            i, j = i - 1, j - 1
            cells.append((i, j))
            continue
        k = (a + 3) // 2 if a % 2 == 1 else (a + 2) // 2
        if a % 2 == 1:  # (1, k)
            for q in range(1, k):
                cells.append((i, j - q))
            i, j = i - 1, j - k
        else:  # (k, 1)
            for q in range(1, k):
                cells.append((i - q, j))
            i, j = i - k, j - 1
        cells.append((i, j))
    return np.array(cells[::-1], dtype=np.int64), cost


def project_local(P: np.ndarray, X: np.ndarray, j: np.ndarray, reach: int = 2) -> np.ndarray:
    """Refine matched sample positions by projecting each point onto the nearby segments of a polyline.

    Parameters
    ----------
    P : ndarray, shape (k, 2)
        Points (motion samples).
    X : ndarray, shape (m, 2)
        Polyline (aligned sketch).
    j : ndarray, shape (k,)
        Fractional indices into ``X`` from the alignment.
    reach : int
        Segments searched either side of ``j``.

    Returns
    -------
    ndarray, shape (k,)
        Fractional indices of the nearest point of ``X`` within reach.
    """
    kern = _project_kernel() if P.shape[1] == 2 else None  # other dimensions: numpy's summation order, as before
    if kern is not None:
        return kern(np.ascontiguousarray(P, dtype=np.float64), np.ascontiguousarray(X, dtype=np.float64),
                    np.ascontiguousarray(j, dtype=np.float64), int(reach))
    return project_local_numpy(P, X, j, reach)


def project_local_numpy(P: np.ndarray, X: np.ndarray, j: np.ndarray, reach: int = 2) -> np.ndarray:
    """:func:`project_local` with numpy (the fallback without numba)."""
    m = X.shape[0]
    base = np.floor(j).astype(int)
    best_d = np.full(j.shape, np.inf)
    best_j = j.copy()
    for off in range(-reach, reach):
        a_i = np.clip(base + off, 0, m - 2)
        a, b = X[a_i], X[a_i + 1]
        ab = b - a
        den = np.einsum("ij,ij->i", ab, ab)
        t = np.where(den > 0, np.einsum("ij,ij->i", P - a, ab) / np.where(den > 0, den, 1.0), 0.0)
        t = np.clip(t, 0.0, 1.0)
        d = np.linalg.norm(a + t[:, None] * ab - P, axis=1)
        better = d < best_d
        best_d = np.where(better, d, best_d)
        best_j = np.where(better, a_i + t, best_j)
    return best_j


def _project_kernel():
    """The numba kernel of :func:`project_local` (None without numba): the same arithmetic, point by point."""
    return compiled(_build_project_kernel)


def _build_project_kernel() -> Callable:
    @njit_cached
    def project(P, X, jf, reach):  # pragma: no cover - compiled
        k, d = P.shape
        m = X.shape[0]
        out = jf.copy()
        for p in range(k):
            base = int(np.floor(jf[p]))
            best_d = np.inf
            for off in range(-reach, reach):
                a_i = min(max(base + off, 0), m - 2)
                den = 0.0
                num = 0.0
                for c in range(d):
                    ab = X[a_i + 1, c] - X[a_i, c]
                    den += ab * ab
                    num += (P[p, c] - X[a_i, c]) * ab
                t = num / den if den > 0 else 0.0
                t = min(max(t, 0.0), 1.0)
                s = 0.0
                for c in range(d):
                    e = (X[a_i, c] + t * (X[a_i + 1, c] - X[a_i, c])) - P[p, c]
                    s += e * e
                dist = np.sqrt(s)
                if dist < best_d:
                    best_d = dist
                    out[p] = a_i + t
        return out

    return project


def refine_end(X: np.ndarray, p: np.ndarray, tangent: np.ndarray, j0: float, window: int, size: float,
                dead_zone: float = 0.015, allowed: np.ndarray | None = None) -> float:
    """Where the sketch crosses the line through the path's end ``p`` normal to the path.

    The nearest point of a wobbly sketch to the end slides along the path
    with the wobble; the crossing of the normal line does not.  Searches
    ``window`` samples either side of the alignment's end ``j0``; returns a
    fractional sample index (``j0`` when there is no nearby crossing, the
    sketch's own end when it stops short of the normal line, or when the
    crossing lies within ``dead_zone`` (fraction of the path's size) of it:
    that much is noise, not overshoot).  ``allowed`` (m,) limits the
    crossings to the samples where the match may begin or end.
    """
    m = X.shape[0]
    nt = float(np.hypot(*tangent)) if len(tangent) == 2 else float(np.linalg.norm(tangent))
    if not nt > 0:
        return j0
    tau = tangent / nt
    g = (X - p) @ tau
    lo, hi = max(0, int(j0) - window), min(m - 1, int(np.ceil(j0)) + window)
    gg = g[lo : hi + 1]
    # the sketch's own end where it starts past the start already heading on / stops short of the end still
    # heading there: a candidate beside the crossings (a path that comes back past its start crossed its normal
    # again a few samples on, and a take that began right on the start was cut there)
    own_start = lo == 0 and g[0] >= 0 and tau @ (X[min(m - 1, 2)] - X[0]) > 0
    own_end = hi == m - 1 and g[-1] < 0 and tau @ (X[-1] - X[max(0, m - 3)]) > 0
    k = np.nonzero((gg[:-1] < 0) & (gg[1:] >= 0))[0]
    if k.size:
        jj = lo + k
        frac = g[jj] / (g[jj] - g[jj + 1])
        cand = jj + frac
        near = np.linalg.norm(X[jj] - p, axis=1) <= 0.1 * size
        if allowed is not None:
            near &= allowed[jj] | allowed[np.minimum(jj + 1, m - 1)]
        if np.any(near):
            cand = cand[near]
            c = float(cand[np.argmin(np.abs(cand - j0))])
            for own, j_own in ((own_start, 0.0), (own_end, float(m - 1))):
                if own and abs(j_own - j0) < abs(c - j0) and np.linalg.norm(X[int(j_own)] - p) <= 0.1 * size:
                    return j_own
            # within noise of the sketch's own end: do not cut (the performer started/stopped right there)
            ci = int(round(c))
            if np.linalg.norm(X[ci] - X[0]) <= dead_zone * size and ci < m // 2:
                return 0.0
            if np.linalg.norm(X[ci] - X[-1]) <= dead_zone * size and ci >= m // 2:
                return float(m - 1)
            return c
    if own_end:
        return float(m - 1)  # stops short of the end, still heading there
    if own_start:
        return 0.0  # starts past the start, already heading on
    return j0


def first_visit(X: np.ndarray, p: np.ndarray, radius: float) -> np.ndarray:
    """True up to the end of the first run of samples of ``X`` (m, d) within ``radius`` of ``p``.

    All True when ``X`` never comes that close (nothing to go by).
    """
    kern = compiled(_build_first_visit_kernel) if X.shape[1] == 2 else None
    if kern is not None:
        return kern(np.asarray(X, dtype=np.float64), float(p[0]), float(p[1]), float(radius))
    inside = row_norms(X - p) <= radius
    m = X.shape[0]
    if not np.any(inside):
        return np.ones(m, dtype=bool)
    j0 = int(np.argmax(inside))
    out_after = np.nonzero(~inside[j0:])[0]
    j1 = m - 1 if out_after.size == 0 else j0 + int(out_after[0]) - 1
    ok = np.zeros(m, dtype=bool)
    ok[: j1 + 1] = True
    return ok


def _build_first_visit_kernel() -> Callable:
    @njit_cached
    def visit(X, px, py, radius):  # pragma: no cover - compiled
        # first_visit in 2-D: the same distances (sqrt(dx * dx + dy * dy), as row_norms), one pass
        m = X.shape[0]
        ok = np.zeros(m, np.bool_)
        j1 = -1
        entered = False
        for j in range(m):
            dx = X[j, 0] - px
            dy = X[j, 1] - py
            inside = np.sqrt(dx * dx + dy * dy) <= radius
            if inside:
                entered = True
                j1 = j
            elif entered:
                break
        if not entered:
            ok[:] = True
            return ok
        ok[: j1 + 1] = True
        return ok

    return visit
